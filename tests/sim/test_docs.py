"""The Python examples of docs/model.md run as written."""

from __future__ import annotations

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "model.md"


def test_model_doc_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "docs/model.md has no Python example"
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), {})
