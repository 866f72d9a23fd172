"""The quick example of ``docs/benchmark.md`` runs as documented (so the page cannot rot)."""

from __future__ import annotations

import shlex
from pathlib import Path

from typer.testing import CliRunner

from workbench.cli.main import app

DOC = Path(__file__).resolve().parents[2] / "docs" / "benchmark.md"


def documented_commands() -> list[list[str]]:
    """``$ workbench ...`` lines of the console blocks, continuations joined, comments cut."""
    text = DOC.read_text(encoding="utf-8").replace("\\\n", " ")
    out = []
    for line in text.splitlines():
        if line.startswith("$ workbench "):
            out.append(shlex.split(line[2:].split("  #")[0]))
    return out


def test_quick_example_runs(tmp_path: Path) -> None:
    quick = [c for c in documented_commands() if "/tmp/small" in c]
    assert len(quick) == 1, "the quick example is missing from docs/benchmark.md"
    args = [str(tmp_path / "small") if a == "/tmp/small" else a for a in quick[0][1:]]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    assert (tmp_path / "small" / "summary.md").is_file()
    assert "2 tests in" in r.output


def test_documented_options_exist() -> None:
    for cmd in documented_commands():
        r = CliRunner().invoke(app, [cmd[1], "--help"])
        assert r.exit_code == 0
        for arg in cmd[2:]:
            if arg.startswith("--"):
                assert arg.strip("[]") in r.output, f"{cmd[1]} has no option {arg}"
