"""The python example of docs/diagnosers.md runs as written."""

from __future__ import annotations

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "diagnosers.md"


def test_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), {})
    expected = float(capsys.readouterr().out.strip().splitlines()[-1])
    assert 0.0 <= expected <= 0.05 * 1.0001


def test_documented_settings_keys_exist():
    from dataclasses import fields

    from workbench.diag.settings import DIAGNOSER_TABLES, General

    text = DOC.read_text()
    for cls in (General, *DIAGNOSER_TABLES.values()):
        for f in fields(cls):
            key = "lambda" if f.name == "lambda_" else f.name
            if key.endswith(("_min", "_max")) and key not in ("p1_min", "p1_max", "t_wall_max"):
                continue  # the redline bands are listed as p1_min, p1_max, ..., t_wall_max
            assert re.search(rf"\b{key}\b", text), key
