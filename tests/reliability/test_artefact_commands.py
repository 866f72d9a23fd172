"""Every command on campaigns with each acquisition artefact of issue 19: no traceback, and a
clean campaign (nominal firings only) passes ``check`` under every artefact."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.sim.artefacts import ISSUE_19

runner = CliRunner()
#: the long firing is left out: 240 s of simulation for nothing the others do not cover
ARTEFACTS = [a for a in ISSUE_19 if a != "long"] + ["repeated-time"]


@pytest.mark.slow  # twelve small campaigns through six commands (about a minute)
@pytest.mark.parametrize("artefact", ARTEFACTS)
def test_every_command_runs_on_every_artefact(tmp_path: Path, artefact: str) -> None:
    camp = tmp_path / "c"
    made = runner.invoke(app, ["-q", "simulate", str(camp), "--tests", "3", "--duration", "12",
                               "--rate", "100", "--artefacts", artefact])  # fmt: skip
    assert made.exit_code == 0, made.output
    settings = tmp_path / "s.toml"
    commands = [
        ["info", str(camp)],
        ["calibrate", str(camp), "-o", str(settings), "--in-sample-only"],
        ["diagnose", str(camp)],
        ["check", str(camp), "--settings", str(settings), "--workers", "0"],
        ["replay", str(camp), "-o", str(tmp_path / "c.rrd")],
        ["convert", str(camp / "T01.mcap"), str(tmp_path / "T01.csv")],
    ]
    for args in commands:
        done = runner.invoke(app, ["-q", *args])
        assert done.exception is None or isinstance(done.exception, SystemExit), (
            args, done.output)  # fmt: skip
        assert done.exit_code == 0, (args, done.output)
        assert "Traceback" not in done.output
