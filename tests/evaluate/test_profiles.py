"""Profiles in the benchmark: realistic jobs, pre-onset false alarms, leave-one-out calibration,
and the side-by-side summary."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from workbench.evaluate.jobs import simulate_job
from workbench.evaluate.metrics import pre_onset_alarms
from workbench.evaluate.report import RESULT_COLUMNS, results_frame, summary_markdown
from workbench.evaluate.run import run_benchmark
from workbench.evaluate.scenarios import BenchConfig, Cell, Job, parse_cells
from workbench.record import Fault


def test_pre_onset_alarms_count_events_between_arming_and_onset():
    t = np.arange(0.0, 20.0, 0.5)
    flags = np.zeros(t.size, dtype=bool)
    flags[(t >= 6.0) & (t < 7.0)] = True  # one event before the onset
    flags[(t >= 8.0) & (t < 8.5)] = True  # a second one
    flags[t >= 12.0] = True  # the detection, after the onset
    fault = Fault("L3", "V2", 12.0, 0.01, 0.5)
    assert pre_onset_alarms(flags, t, fault, 4.0) == 2.0
    assert pre_onset_alarms(flags, t, fault, 8.6) == 0.0
    assert math.isnan(pre_onset_alarms(flags, t, None, 4.0))


def test_realistic_jobs_draw_their_operating_point_and_variation():
    config = BenchConfig(duration_s=12.0, rate_hz=200.0, window_s=3.0, profile="realistic")
    job = Job(Cell("nominal"), 1, config)
    op = job.operating_point
    assert 25.0 <= op.pc_bar <= 36.0 and 4.0 <= op.mr <= 4.8
    assert Job(Cell("nominal"), 1, BenchConfig()).operating_point.pc_bar == 30.0
    record = simulate_job(job)
    assert record.meta.extra["profile"] == "realistic"


def test_summary_puts_profiles_side_by_side_with_the_paper():
    rows = []
    for profile, gd in (("ideal", 99.0), ("realistic", 40.0)):
        for failure, tr, inten in (("L3", "quick", "max"), ("nominal", "", "")):
            for diag in ("PI", "KF-P", "KF-T", "redline"):
                for sec in ("V2", "any"):
                    rows.append({
                        "failure": failure, "transient": tr, "intensity": inten, "seed": 0,
                        "diagnoser": diag, "section": sec, "setting": "calibrated",
                        "gd": gd if failure == "L3" else math.nan, "fd": 0.0,
                        "fa_firing": 1.0 if failure == "nominal" else math.nan,
                        "fa_pre_onset": 3.0 if failure == "L3" else math.nan,
                        "profile": profile, "flagged": True, "gd_whole": gd,
                    })  # fmt: skip
    md = summary_markdown(results_frame(rows, RESULT_COLUMNS), None, {})
    side = md.split("## Profiles side by side")[1].split("## Setting")[0]
    assert "| PI | *paper* | *99.2* |" in side
    assert "| PI | ideal | 99.0 |" in side and "| PI | realistic | 40.0 |" in side
    assert "## Setting: calibrated (profile realistic)" in md
    assert "3 in 1/1 tests" in md  # pre-onset alarms of the faulty test


def test_leave_one_out_benchmark_scores_every_nominal_run_out_of_sample():
    config = BenchConfig(duration_s=12.0, rate_hz=500.0, window_s=3.0)
    result = run_benchmark(
        cells=parse_cells(["L3/quick/max", "nominal"]),
        seeds=1,
        config=config,
        n_calibration=2,
        threshold_scales=(1.0,),
        workers=0,
        profiles=("realistic",),
    )
    df: pd.DataFrame = result.results
    assert set(df.profile) == {"realistic"}
    nominal = df[(df.failure == "nominal") & (df.setting == "calibrated")]
    assert sorted(set(nominal.seed)) == [0, 100_000, 100_001]  # the whole pool, each left out
    assert (
        "leave-one-out over 3 nominal runs"
        in result.info["setting 'calibrated', profile realistic"]
    )
    faulty = df[df.failure == "L3"]
    assert faulty.fa_pre_onset.notna().any()
