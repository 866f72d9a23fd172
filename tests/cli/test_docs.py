"""docs/cli.md cannot rot: its session runs as written, and it covers every command."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from workbench.cli.commands import COMMANDS
from workbench.cli.main import app

DOC = Path(__file__).resolve().parents[2] / "docs" / "cli.md"


def session() -> list[tuple[list[str], set[int]]]:
    """``(argv, allowed exit codes)`` of every ``$ workbench`` line of the console blocks."""
    out = []
    for block in re.findall(r"```console\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S):
        for line in block.splitlines():
            if not line.startswith("$ workbench "):
                continue
            command, _, comment = line[2:].partition("  #")
            codes = {int(c) for c in re.findall(r"\d+", comment)} if "exit" in comment else {0}
            out.append((shlex.split(command)[1:], codes))
    return out


def test_every_command_has_a_section_and_an_example() -> None:
    text = DOC.read_text(encoding="utf-8")
    run = {argv[0] for argv, _ in session()}
    for name in COMMANDS:
        assert f"\n## {name}\n" in text, name
        assert name in run, name


def test_the_vocabulary_table_names_real_options() -> None:
    text = DOC.read_text(encoding="utf-8")
    table = text.split("## One vocabulary")[1].split("\n\n")[1]
    for row in table.splitlines()[2:]:
        options, _, commands = row.replace("\\|", "/").strip("|").split("|")
        names = re.findall(r"--[a-z-]+", options)
        for command in re.findall(r"[a-z]+", commands.split("(")[0]):
            if command not in COMMANDS:
                continue
            help_text = CliRunner().invoke(app, [command, "--help"]).stdout
            for name in names:
                assert name in help_text, (command, name)


def test_the_session_runs_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    for argv, codes in session():
        result = CliRunner().invoke(app, argv)
        assert result.exit_code in codes, (argv, result.output)
        assert "Traceback" not in result.output
    assert (tmp_path / "leak.rrd").is_file() and (tmp_path / "settings.toml").is_file()
    assert (tmp_path / "leak_csv" / "T02.csv").is_file()
    assert (tmp_path / "small" / "summary.md").is_file()
