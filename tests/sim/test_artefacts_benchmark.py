"""``benchmarks/artefacts.py`` runs one small cell and prints its table row."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "artefacts.py"


def test_one_cell_prints_its_row(capsys):
    spec = importlib.util.spec_from_file_location("wb_artefacts_bench", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["wb_artefacts_bench"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    argv = ["--profile", "realistic", "--artefact", "nan", "--nominal", "3", "--duration", "12",
            "--rate", "50", "--workers", "1"]  # fmt: skip
    assert module.main(argv) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| real")]
    assert len(rows) == 1 and rows[0].count("|") == 15  # 14 columns
