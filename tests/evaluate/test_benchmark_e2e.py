"""A small benchmark end to end: real simulator, real diagnosers, files and columns; the Dask
path against the serial path on a LocalCluster."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.evaluate.report import RESULT_COLUMNS, TRADEOFF_COLUMNS, VERDICT_ROWS
from workbench.evaluate.run import run_benchmark
from workbench.evaluate.scenarios import BenchConfig, parse_cells

SHORT = BenchConfig(duration_s=12.0, window_s=3.0)  # onset 7 s; windows [4, 7) and [7, 10)
CELLS = ("L3/quick/max", "L1/quick/max", "nominal")


@pytest.fixture(scope="module")
def cli_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bench") / "out"
    args = ["benchmark", "--seeds", "1", "--duration", "12", "--window", "3", "--out", str(out),
            "--calibration-runs", "1", "--workers", "0"]  # fmt: skip
    for c in CELLS:
        args += ["--cells", c]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "3 tests in" in r.output
    return out


def test_files_written(cli_out: Path) -> None:
    names = sorted(p.name for p in cli_out.iterdir())
    assert names == ["heatmap_calibrated.png", "heatmap_paper.png", "results.csv",
                     "summary.md", "tradeoff.csv", "tradeoff.png"]  # fmt: skip
    for png in ("heatmap_calibrated.png", "tradeoff.png"):
        assert (cli_out / png).read_bytes()[:4] == b"\x89PNG"


def test_results_columns_and_rows(cli_out: Path) -> None:
    df = pd.read_csv(cli_out / "results.csv", keep_default_na=False, na_values=[""])
    assert tuple(df.columns) == RESULT_COLUMNS
    # 3 tests x 2 settings x 4 diagnosers x (5 branches + any), and one isolation row per
    # test and setting
    assert len(df[df.diagnoser != VERDICT_ROWS]) == 3 * 2 * 4 * 6
    assert len(df[df.diagnoser == VERDICT_ROWS]) == 3 * 2
    assert set(df.setting) == {"paper", "calibrated"}
    assert set(df.diagnoser) == {"PI", "KF-P", "KF-T", "redline", VERDICT_ROWS}
    assert set(df.failure) == {"L3", "L1", "nominal"}
    assert df.gd.between(0, 100).all() or df.gd.isna().any()
    nominal = df[df.failure == "nominal"]
    assert nominal.gd.isna().all() and nominal.delay_s.isna().all()
    assert nominal.fa_firing.notna().all()
    trade = pd.read_csv(cli_out / "tradeoff.csv", keep_default_na=False, na_values=[""])
    assert tuple(trade.columns) == TRADEOFF_COLUMNS


def test_l3_max_quick_is_detected_on_v2_by_the_hydraulic_diagnosers(cli_out: Path) -> None:
    df = pd.read_csv(cli_out / "results.csv", keep_default_na=False, na_values=[""])
    cal = df[(df.setting == "calibrated") & (df.failure == "L3") & (df.section == "V2")]
    for diag in ("PI", "KF-P"):
        row = cal[cal.diagnoser == diag].iloc[0]
        assert row.gd > 80.0, row.to_dict()
        assert row.fd == 0.0
        assert 0.0 <= row.delay_s < 1.0
    # isolation: the hydraulic diagnosers stay silent on the other branches
    others = df[
        (df.setting == "calibrated")
        & (df.failure == "L3")
        & df.section.isin(["M", "V1", "V3", "T"])
        & df.diagnoser.isin(["PI", "KF-P"])
    ]
    assert not others.flagged.any()


def test_summary_tables(cli_out: Path) -> None:
    text = (cli_out / "summary.md").read_text()
    assert "### L3: gd and fd [%]" in text and "### L1: gd and fd [%]" in text
    assert "*paper KF-P gd %*" in text
    assert "### Isolation" in text and "## Trade-off when the threshold varies" in text


def test_trade_off_is_monotone(cli_out: Path) -> None:
    trade = pd.read_csv(cli_out / "tradeoff.csv", keep_default_na=False, na_values=[""])
    nominal = trade[(trade.failure == "nominal") & (trade.section == "any")]
    # a higher threshold flags a subset of the samples (alarm *events* need not fall: a low
    # threshold can merge several alarms into one), so fd and gd cannot rise with the scale
    for _, g in nominal.groupby("diagnoser"):
        fd = g.sort_values("scale").fd.to_numpy()
        assert all(a >= b - 1e-9 for a, b in zip(fd, fd[1:], strict=False))
    faulty = trade[(trade.failure == "L3") & (trade.section == "V2")]
    for _, g in faulty.groupby("diagnoser"):
        gd = g.sort_values("scale").gd.to_numpy()
        assert all(a >= b - 1e-9 for a, b in zip(gd, gd[1:], strict=False))


def test_dask_local_cluster_equals_serial(dask_address: str) -> None:
    cells = parse_cells(["L3/slow/mid", "nominal"])
    kw = dict(cells=cells, seeds=1, config=SHORT, n_calibration=1, threshold_scales=(0.5, 1.0))
    serial = run_benchmark(workers=0, **kw)
    dask = run_benchmark(scheduler=dask_address, **kw)  # a local cluster of 2 workers
    pd.testing.assert_frame_equal(serial.results, dask.results)
    pd.testing.assert_frame_equal(serial.tradeoff, dask.tradeoff)
    assert not math.isnan(serial.results.gd.max())


def test_bad_options_exit_2(tmp_path: Path) -> None:
    runner = CliRunner()
    r = runner.invoke(app, ["benchmark", "--duration", "10", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "too short" in r.output and "need at least 26 s" in r.output
    r = runner.invoke(app, ["benchmark", "--cells", "L9/quick/max", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "unknown failure 'L9'" in r.output
    r = runner.invoke(app, ["benchmark", "--scheduler", "localhost:1", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "expected tcp://HOST:PORT" in r.output
    r = runner.invoke(app, ["benchmark", "--settings", str(tmp_path / "none.toml")])
    assert r.exit_code == 2 and "no such settings file" in r.output


def test_existing_scheduler_equals_serial() -> None:
    from distributed import LocalCluster

    cells = parse_cells(["L3/quick/mid"])
    kw = dict(cells=cells, seeds=1, config=SHORT, n_calibration=1, threshold_scales=(1.0,))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:  # fmt: skip
        remote = run_benchmark(scheduler=cluster.scheduler_address, **kw)
    serial = run_benchmark(workers=0, **kw)
    pd.testing.assert_frame_equal(serial.results, remote.results)
    assert remote.info["workers"] == cluster.scheduler_address
