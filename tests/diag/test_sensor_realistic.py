"""Sensor checks on a realistic bench: throttle steps re-settle the relations, and the
relation CUSUMs are designed against the nominal residual's slow wander."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from workbench.diag import default_settings
from workbench.diag.sensor import build_sensor_check, default_sensor_settings
from workbench.diag.sensor.calibrate import design, largest_window_mean
from workbench.diag.sensor.relation import PC_CHANNEL, throttle_steps
from workbench.record import TestRecord

RATE = 200.0


def _with(rec: TestRecord, **columns: np.ndarray) -> TestRecord:
    """``rec`` with channels replaced or added (``V2_Q`` names ``V2.Q``)."""
    names = list(rec.channels)
    rows = list(rec.data)
    for key, x in columns.items():
        ch = PC_CHANNEL if key == "Pc" else key.replace("_", ".", 1)
        if ch in names:
            rows[names.index(ch)] = x
        else:
            names.append(ch)
            rows.append(x)
    return TestRecord(rec.t, np.vstack(rows), tuple(names), rec.meta)


def _pc(t: np.ndarray, step_at: float | None, rng: np.random.Generator) -> np.ndarray:
    """30 bar chamber pressure with 0.1 bar noise, a 6-bar ramp over 1 s from ``step_at``."""
    pc = 30e5 + 0.1e5 * rng.standard_normal(t.size)
    if step_at is not None:
        pc += 6e5 * np.clip(t - step_at, 0.0, 1.0)
    return pc


def test_throttle_steps_finds_a_ramp_and_not_the_noise() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 30.0, 1.0 / RATE)
    assert throttle_steps(t, _pc(t, None, rng), 1e5) == []
    steps = throttle_steps(t, _pc(t, 15.0, rng), 1e5)
    assert len(steps) == 1
    start, end = steps[0]
    assert 13.5 < start < 15.5 and 15.5 < end < 17.5


def test_a_throttle_step_re_learns_the_relation_and_a_later_bias_is_still_seen(
    make_synth: Any,
) -> None:
    rec = make_synth(n=6000, rate_hz=RATE, seed=3)  # t from -2 s to 28 s
    rng = np.random.default_rng(1)
    q = rec["V2.Q"].copy()
    q[rec.t >= 12.0] += 0.03  # the new operating point's flow, off the calibrated orifice law
    s = default_settings(RATE)
    sensor = default_sensor_settings(s)

    def orifice(r: TestRecord):
        return build_sensor_check("orifice", "V2", s, sensor, r).run(r)

    without_step = orifice(_with(rec, V2_Q=q, Pc=_pc(rec.t, None, rng)))
    assert without_step.flag.any()  # a steady-state relation moved by the new point
    stepped = _with(rec, V2_Q=q, Pc=_pc(rec.t, 11.5, rng))
    tr = orifice(stepped)
    assert not tr.flag.any()
    assert "throttle_steps" in tr.info
    # re-armed at the new point: a flowmeter bias after the re-learning is still flagged
    q2 = q.copy()
    q2[rec.t >= 24.0] += 0.05
    late = orifice(_with(stepped, V2_Q=q2))
    assert late.first_alarm_s is not None and 24.0 <= late.first_alarm_s < 25.0


def test_largest_window_mean_is_the_largest_absolute_block_mean() -> None:
    x = np.zeros(100)
    x[40:50] = -2.0
    x[10] = np.nan
    assert largest_window_mean(x, 10) == pytest.approx(2.0)
    assert largest_window_mean(x, 20) == pytest.approx(1.0)
    assert largest_window_mean(np.full(5, np.nan), 10) == 0.0


def test_the_wander_widens_delta_and_the_design_still_meets_the_target() -> None:
    from workbench.diag.cusum import expected_false_alarms

    s = default_settings(RATE)
    sensor = default_sensor_settings(s)
    key = "energy/V2"
    r = sensor.relations[key]
    wander = 1.5 * r.sigma_lr
    wide = design(
        replace(sensor, relations={**sensor.relations, key: replace(r, wander=wander)}), s
    )
    w = wide.relations[key]
    assert w.delta == pytest.approx(sensor.general.wander_factor * wander)
    assert w.delta > r.delta
    # the design holds with mu0 off by the whole wander
    n = len(wide.relations)
    fa = expected_false_alarms(w.delta, w.lambda_, w.sigma_lr, s.general.rate_hz,
                               s.general.firing_s, wander)  # fmt: skip
    assert fa <= sensor.general.target_false_alarms / n * (1 + 1e-6)
    assert math.isfinite(w.lambda_)


def test_batch_means_average_a_ripple_that_a_short_lag_window_keeps() -> None:
    from workbench.diag.cusum import long_run_sigma
    from workbench.diag.sensor.calibrate import block_means

    rate = 1000.0
    t = np.arange(0.0, 60.0, 1.0 / rate)
    rng = np.random.default_rng(2)
    white = 0.3 * rng.standard_normal(t.size)
    x = white + 1.0 * np.sin(2 * np.pi * 2.3 * t)  # the supply ripple through a static law
    width = int(rate)  # 1 s blocks
    means = block_means(x, width)
    assert means.size == 60
    batch = float(np.std(means) * np.sqrt(width))
    # the ripple mostly averages out over a block (what the CUSUM sums); a Bartlett window of
    # half a period keeps its whole power
    bartlett = long_run_sigma(x, max_lag=200)
    assert batch < bartlett / 2.0
    # on white noise alone both are its sigma
    assert float(np.std(block_means(white, width))) * np.sqrt(width) == pytest.approx(0.3, rel=0.3)
    y = x.copy()
    y[:600] = np.nan  # a block with fewer than half its samples valid is dropped
    assert block_means(y, width).size == 59
