"""``workbench sweep`` over the small campaign: grid, rows, summary and trade-off direction."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.errors import WorkbenchError
from workbench.evaluate.sweep import SWEEP_COLUMNS, parse_grid


def test_parse_grid() -> None:
    assert parse_grid("2, 5,10", "lambda") == (2.0, 5.0, 10.0)
    with pytest.raises(WorkbenchError, match="--lambda: expected positive numbers"):
        parse_grid("2,-1", "lambda")
    with pytest.raises(WorkbenchError, match="--delta: expected comma-separated numbers"):
        parse_grid("a,b", "delta")


def test_sweep_end_to_end(small_campaign: Path, settings_files: dict, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    r = CliRunner().invoke(app, [
        "sweep", str(small_campaign), "--settings", str(settings_files["calibrated"]),
        "--lambda", "2,1e6", "--delta", "1", "--out", str(out), "--workers", "0",
    ])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "base settings: " in r.output and "alarms/firing" in r.output
    rows = pd.read_csv(out / "sweep.csv")
    assert tuple(rows.columns) == SWEEP_COLUMNS
    # 3 tests x 2 grid points x (4 diagnosers + all)
    assert len(rows) == 3 * 2 * 5
    summary = pd.read_csv(out / "sweep_summary.csv")
    allrow = summary[summary.diagnoser == "all"].set_index("lambda")
    # lambda = 2 at 1 kHz: alarms on both nominal tests; the anomaly is caught either way
    assert allrow.loc[2.0, "nominal_tests_alarmed"] == 2
    assert allrow.loc[2.0, "alarms_per_nominal_firing"] > 1.0
    assert allrow.loc[2.0, "detected_pct"] == 100.0
    # a huge lambda silences every CUSUM: only the (unchanged) redlines can alarm
    cusums = summary[summary.diagnoser.isin(["PI", "KF-P", "KF-T"])].set_index(
        ["diagnoser", "lambda"]
    )
    for diag in ("PI", "KF-P", "KF-T"):
        assert cusums.loc[(diag, 1e6), "alarms_per_nominal_firing"] == 0.0
        assert cusums.loc[(diag, 1e6), "detected_pct"] == 0.0
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"
