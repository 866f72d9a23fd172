"""Diagnosers whose channels a test lacks are skipped, and the user is told which and why."""

from __future__ import annotations

import numpy as np
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.diag.run import missing_inputs, run_diagnosers
from workbench.record import TestRecord

runner = CliRunner()


def _csv(path, columns: list[str], n: int = 50) -> None:
    t = np.arange(n) / 100.0
    rows = [",".join(["t", *columns])]
    rows += [",".join([f"{ti:.2f}"] + ["1.0"] * len(columns)) for ti in t]
    path.write_text("\n".join(rows) + "\n")


def test_missing_inputs_names_the_lacking_channels():
    t = np.arange(10) / 100.0
    rec = TestRecord(t, np.ones((3, t.size)), ["V2.P1", "V2.P2", "V2.Q"])
    missing = missing_inputs(rec, sections=["V2"])
    assert "PI/V2" not in missing and "KF-P/V2" not in missing
    assert missing["KF-T/V2"] == ("V2.T_in", "V2.T_wall", "V2.T_out")
    assert "redline/V2" not in missing  # a redline runs on whatever of its channels is present
    keys = {tr.key for tr in run_diagnosers(rec, sections=["V2"])}
    assert keys == {"PI/V2", "KF-P/V2", "redline/V2"}  # exactly the ones not reported missing


def test_diagnose_reports_skipped_diagnosers(tmp_path):
    path = tmp_path / "partial.csv"
    _csv(path, ["V2.P1", "V2.P2", "V2.Q"])
    result = runner.invoke(app, ["diagnose", str(path)])
    assert result.exit_code == 0, result.output
    assert "not run, channels missing:" in result.output
    assert "PI/M (M.Q, M.P1, M.P2)" in result.output
    assert "PI/V2 (" not in result.output


def test_diagnose_with_no_usable_channel_is_an_error(tmp_path):
    path = tmp_path / "wrong_tags.csv"
    _csv(path, ["PT-V2-01", "FT-V2-01"])
    result = runner.invoke(app, ["diagnose", str(path)])
    assert result.exit_code == 2
    line = result.output.strip()
    assert len(line.splitlines()) == 1
    assert line.startswith(f"workbench: error: {path}: no diagnoser can run")
    assert "[tags]" in line
