"""Scoring of hand-built traces, and the threshold re-decision used for the trade-off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.diag.base import Trace
from workbench.evaluate.jobs import flags_at_scale, score_traces
from workbench.evaluate.scenarios import BenchConfig, Cell, Job

CFG = BenchConfig(duration_s=12.0, rate_hz=100.0, window_s=3.0)  # onset 7 s, windows 3 s
T = np.arange(-2.0, 12.0, 0.01)


def trace(diagnoser: str, section: str, flag: np.ndarray, s: np.ndarray | None = None,
          threshold: float = 1.0, persist_s: float = 0.0) -> Trace:  # fmt: skip
    n = T.size
    s1 = np.zeros(n) if s is None else s
    return Trace(
        diagnoser=diagnoser, section=section, t=T, estimate=np.zeros(n), variance=np.zeros(n),
        residual=np.zeros(n), normalised=np.zeros(n), s1=s1, s2=np.zeros(n),
        threshold=threshold, flag=flag, status=np.zeros(n, np.int8),
        info={"persist_s": persist_s},
    )  # fmt: skip


def between(a: float, b: float) -> np.ndarray:
    return (T >= a - 1e-9) & (T < b - 1e-9)


def test_score_traces_rates_delay_lead_and_any_section() -> None:
    job = Job(Cell("L3", "quick", "max"), 0, CFG)
    traces = [
        trace("KF-P", "V2", between(7.5, 12.0)),  # detects 0.5 s after onset
        trace("KF-P", "V3", between(5.0, 5.5)),  # a false alarm elsewhere
        trace("redline", "V2", between(9.0, 12.0)),  # redline 2 s after onset
        trace("redline", "V3", np.zeros(T.size, bool)),
    ]
    rows = {
        (r["diagnoser"], r["section"]): r
        for r in score_traces(traces, T, job, CFG.windows, "calibrated")
    }
    assert set(rows) == {("KF-P", "V2"), ("KF-P", "V3"), ("KF-P", "any"), ("redline", "V2"),
                         ("redline", "V3"), ("redline", "any")}  # fmt: skip
    v2 = rows[("KF-P", "V2")]
    assert v2["gd"] == pytest.approx(100.0 * 2.5 / 3.0)
    assert v2["fd"] == pytest.approx(0.0)
    assert v2["delay_s"] == pytest.approx(0.5)
    assert v2["redline_delay_s"] == pytest.approx(2.0)
    assert v2["lead_s"] == pytest.approx(1.5)
    assert v2["flagged"] is True and v2["first_alarm_s"] == pytest.approx(7.5)
    v3 = rows[("KF-P", "V3")]
    assert v3["fd"] == pytest.approx(100.0 * 0.5 / 3.0) and v3["fa_events"] == 1
    assert math.isnan(v3["delay_s"]) and v3["flagged"] is False
    anyb = rows[("KF-P", "any")]
    assert anyb["fd"] == pytest.approx(v3["fd"]) and anyb["gd"] == pytest.approx(v2["gd"])
    assert math.isnan(anyb["fa_firing"])  # only nominal runs count alarms per firing
    assert rows[("redline", "V2")]["lead_s"] == pytest.approx(0.0)


def test_nominal_run_rows() -> None:
    job = Job(Cell("nominal"), 0, CFG)
    # before the steady state (not counted), in the nominal window, in the control window
    flags = between(3.0, 3.2) | between(5.0, 5.2) | between(8.0, 8.1)
    (row, _) = score_traces([trace("PI", "V2", flags)], T, job, CFG.windows, "paper")
    assert math.isnan(row["gd"]) and math.isnan(row["delay_s"]) and math.isnan(row["lead_s"])
    assert row["fd"] == pytest.approx(100.0 * 0.2 / 3.0)
    assert row["fa_events"] == 1
    assert row["fa_firing"] == 2  # steady state [4, 10) s of this 12 s test
    assert row["flagged"] is True


def test_flags_at_scale_reproduce_and_rescale() -> None:
    s = np.clip(np.sin(T), 0.0, None) * 3.0  # a sum rising to 3 then back to 0
    flag = s > 1.5
    tr = trace("KF-P", "V2", flag, s=s, threshold=1.5)
    assert np.array_equal(flags_at_scale(tr, 1.0), flag)
    assert np.array_equal(flags_at_scale(tr, 0.5), s > 0.75)
    assert not flags_at_scale(tr, 3.0).any()


def test_flags_at_scale_with_persistence() -> None:
    s = np.zeros(T.size)
    s[100:105] = 2.0  # above for 5 samples (0.05 s)
    s[200:230] = 2.0  # above for 30 samples (0.30 s)
    tr = trace("PI", "V2", np.zeros(T.size, bool), s=s, threshold=1.0, persist_s=0.095)
    f = flags_at_scale(tr, 1.0)
    assert not f[100:105].any()
    # flag from the sample where the rule has held 0.095 s (10th above sample: 10 x 0.01 s)
    assert np.flatnonzero(f).tolist() == list(range(209, 230))
