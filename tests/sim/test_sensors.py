"""Sensor models: thermocouple lag, sensor faults, the derived mixture ratio."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.record import Fault
from workbench.sim import SimSpec, default_bench, simulate
from workbench.sim.sensors import first_order_lag


def test_first_order_lag_is_exact_for_a_ramp_and_a_step():
    dt, tau = 0.01, 0.3
    t = np.arange(0, 3, dt)
    ramp = first_order_lag(t.copy(), dt, tau)
    exact = t - tau * (1 - np.exp(-t / tau))  # tau y' = t - y, y(0) = 0
    np.testing.assert_allclose(ramp, exact, atol=1e-12)
    step = first_order_lag(np.ones_like(t), dt, tau)
    np.testing.assert_allclose(step, 1.0)


def test_wall_thermocouple_lags_the_wall_node():
    res = simulate(SimSpec(duration_s=6.0, noise=False))
    tau = default_bench().sensors.wall_tc_tau_s
    truth, meas = res.truth["V2.T_wall"], res.record["V2.T_wall"]
    heating = (res.truth.t > 0.5) & (res.truth.t < 2.5)
    assert np.all(meas[heating] < truth[heating])  # behind while the wall heats up
    # the reading obeys tau dy/dt = u - y (central differences on the noise-free 1 kHz samples)
    lhs = meas + tau * np.gradient(meas, res.truth.t)
    assert np.max(np.abs(lhs - truth)[heating]) < 0.05  # K, against a 250 K rise
    assert np.max(np.abs(meas - truth)[heating]) > 5.0  # the lag is not negligible
    assert np.array_equal(res.record["V2.P2"], res.truth["V2.P2"])  # no noise, no lag


def run_with(fault):
    return simulate(SimSpec(duration_s=6.0, rate_hz=500.0, seed=3, faults=(fault,)))


def test_bias_and_drift_add_to_the_clean_reading():
    clean = simulate(SimSpec(duration_s=6.0, rate_hz=500.0, seed=3))
    bias = run_with(Fault("bias", "V2", 4.0, 0.5, 0.2e5, channel="V2.P2"))
    d = bias.record["V2.P2"] - clean.record["V2.P2"]
    t = clean.record.t
    np.testing.assert_allclose(d[t < 4.0], 0.0, atol=1e-6)
    np.testing.assert_allclose(d[t >= 4.5], 0.2e5, rtol=1e-9)
    assert d[np.searchsorted(t, 4.25)] == pytest.approx(0.1e5, rel=1e-6)
    drift = run_with(Fault("drift", "V3", 4.0, 0.0, 0.5, channel="V3.T_out"))
    d = drift.record["V3.T_out"] - clean.record["V3.T_out"]
    np.testing.assert_allclose(d, 0.5 * np.maximum(t - 4.0, 0.0), atol=1e-9)
    # sensor faults leave the physics alone
    assert np.array_equal(drift.truth.data, clean.truth.data)


def test_stuck_holds_and_dropout_loses_samples():
    stuck = run_with(Fault("stuck", "V1", 4.0, 0.0, 0.0, channel="V1.P2"))
    y, t = stuck.record["V1.P2"], stuck.record.t
    after = t >= 4.0
    assert np.unique(y[after]).size == 1
    assert np.unique(y[~after]).size > 100
    drop = run_with(Fault("dropout", "M", 2.0, 0.0, 0.25, channel="M.Q"))
    missing = ~drop.record.valid("M.Q")
    t = drop.record.t
    assert not missing[t < 2.0].any()
    assert missing[t >= 2.0].mean() == pytest.approx(0.25, abs=0.03)
    assert drop.record.valid("M.P1").all()


def test_measured_mixture_ratio_comes_from_the_measured_feed_flows(nominal):
    rec = nominal.record
    burning = (rec.t > 5.0) & (rec.t < 12.0)
    ratio = rec["GOX.Q"][burning] / rec["GH2.Q"][burning]
    np.testing.assert_allclose(rec["chamber.MR"][burning], ratio)
    assert np.all(rec["chamber.MR"][rec.t < -0.5] == 0.0)  # no flow before ignition
