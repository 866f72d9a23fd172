"""Diagnosers on simulated tests (workbench.sim): detection, isolation, false alarms."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.diag import Status, build, calibrate, run_diagnosers

ONSET_S = 15.0


def _by_key(traces):
    return {tr.key: tr for tr in traces}


def test_nominal_test_raises_no_flag(sim_nominal, sim_settings):
    traces = run_diagnosers(sim_nominal[2], sim_settings)
    assert len(traces) == 20
    flagged = [tr.key for tr in traces if tr.flag.any()]
    assert flagged == []


@pytest.mark.parametrize("name", ["PI", "KF-P"])
def test_l3_max_quick_flagged_within_1s(name, simulate_fault, sim_settings):
    rec = simulate_fault("L3", 0.01, 0.5, ONSET_S)
    tr = _by_key(run_diagnosers(rec, sim_settings, sections=["V2"]))[f"{name}/V2"]
    assert tr.first_alarm_s is not None
    assert ONSET_S <= tr.first_alarm_s <= ONSET_S + 1.0
    # the flag stays up while the failure persists (armed part after onset)
    after = (rec.t > ONSET_S + 1.0) & (rec.t < rec.t[-1] - sim_settings.general.end_margin_s)
    assert tr.flag[after].mean() > 0.95


@pytest.mark.parametrize("transient_s", [0.01, 2.0])
def test_l1_not_flagged_by_hydraulic_diagnosers(transient_s, simulate_fault, sim_settings):
    rec = simulate_fault("L1", transient_s, 0.5, ONSET_S)
    traces = _by_key(run_diagnosers(rec, sim_settings, diagnosers=["PI", "KF-P"]))
    assert [k for k, tr in traces.items() if tr.flag.any()] == []


def test_kft_on_l1_as_measured(simulate_fault, sim_settings):
    """Measured (docs/diagnosers.md): T_wall is an input of Eq. 11, but the water probes and
    the wall thermocouple respond with different lags, so an abrupt max L1 leaves a transient in
    the KF-T innovation on every branch: flagged within 1.5 s of the onset, not for the whole
    test. The redlines flag the wall temperature."""
    rec = simulate_fault("L1", 0.01, 0.5, ONSET_S)
    traces = _by_key(run_diagnosers(rec, sim_settings, diagnosers=["KF-T", "redline"]))
    for section in ("M", "V1", "V2", "V3", "T"):
        tr = traces[f"KF-T/{section}"]
        assert tr.first_alarm_s is not None, section
        assert ONSET_S <= tr.first_alarm_s <= ONSET_S + 1.5, section
        assert tr.flag.mean() < 0.3, section  # a transient detection, not a sustained one
    assert traces["redline/V2"].first_alarm_s is not None
    assert traces["redline/V2"].first_alarm_s > ONSET_S


def test_kft_holds_through_a_slow_l1(simulate_fault, sim_settings):
    """A slow max L1 moves the chamber pressure over 2 s: KF-T holds its CUSUM while the
    operating point moves (as for a throttle step; docs/diagnosers.md), so the lag transient
    is not flagged by KF-T; the redlines still flag the wall temperature."""
    rec = simulate_fault("L1", 2.0, 0.5, ONSET_S)
    traces = _by_key(run_diagnosers(rec, sim_settings, diagnosers=["KF-T", "redline"]))
    for section in ("M", "V1", "V2", "V3", "T"):
        tr = traces[f"KF-T/{section}"]
        ramp = (rec.t > ONSET_S + 0.5) & (rec.t < ONSET_S + 2.0)
        assert np.all(tr.status[ramp] == Status.WARMUP), section
    assert traces["redline/V2"].first_alarm_s is not None


def test_kft_silent_on_low_l1(simulate_fault, sim_settings):
    """A 10 % L1 stays inside KF-T's threshold on every branch (measured: no flag)."""
    rec = simulate_fault("L1", 0.01, 0.1, ONSET_S)
    assert not any(tr.flag.any() for tr in run_diagnosers(rec, sim_settings, diagnosers=["KF-T"]))


def test_kfp_at_100hz(simulate_fault):
    """Same diagnosers at 100 Hz (sample period 13 times the hydraulic time constant):
    calibrated at 100 Hz, a nominal test stays silent and L3 max quick is flagged in 1 s."""
    from workbench.sim import SimSpec, simulate

    nominal = [
        simulate(SimSpec(test_id=f"N{i}", duration_s=30.0, seed=300 + i, rate_hz=100.0)).record
        for i in range(3)
    ]
    s = calibrate(nominal[:2])
    assert s.general.rate_hz == pytest.approx(100.0)
    assert not any(tr.flag.any() for tr in run_diagnosers(nominal[2], s))
    rec = simulate_fault("L3", 0.01, 0.5, ONSET_S, rate_hz=100.0)
    tr = _by_key(run_diagnosers(rec, s, sections=["V2"]))["KF-P/V2"]
    assert ONSET_S <= tr.first_alarm_s <= ONSET_S + 1.0


def _sensor_fault_test(kind: str, channel: str, intensity: float):
    from workbench.record import Fault
    from workbench.sim import SimSpec, simulate

    fault = Fault(kind, channel.split(".")[0], ONSET_S, 0.01, intensity, channel=channel)
    return simulate(SimSpec(test_id="S", duration_s=30.0, seed=8, faults=(fault,))).record


@pytest.mark.parametrize("channel", ["V2.P2", "V2.Q", "V2.T_out"])
def test_sensor_dropout_raises_no_flag(channel, sim_settings):
    """A flaky sensor (30 % of samples lost from 15 s) is handled inside update: no flag,
    the lost samples reported as MISSING, estimates stay finite."""
    rec = _sensor_fault_test("dropout", channel, 0.3)
    lost = rec.t[~rec.valid(channel)]
    assert lost.size > 1000 and lost.min() >= ONSET_S
    for tr in run_diagnosers(rec, sim_settings, sections=["V2"]):
        assert not tr.flag.any(), tr.key
        uses = channel in build(tr.diagnoser, "V2", sim_settings).channels
        armed_lost = ~rec.valid(channel) & (tr.status != Status.WARMUP)
        if uses:
            assert np.all(tr.status[armed_lost] == Status.MISSING), tr.key
        if tr.diagnoser != "redline":
            assert np.all(np.isfinite(tr.estimate)), tr.key


def test_p2_sensor_bias_flagged_by_kfp_and_pi(sim_settings):
    """A +0.5 bar bias on V2.P2 (10 sigma of the sensor) is seen by the model-based diagnosers
    within 1 s; the operating-point redline (P2 against P1, band of a few sigmas on a
    campaign without test-to-test variation) sees it too, after the onset only."""
    rec = _sensor_fault_test("bias", "V2.P2", 0.5e5)
    traces = _by_key(run_diagnosers(rec, sim_settings, sections=["V2"]))
    for key in ("KF-P/V2", "PI/V2"):
        assert traces[key].first_alarm_s is not None and traces[key].first_alarm_s >= ONSET_S
        assert traces[key].first_alarm_s <= ONSET_S + 1.0
    first = traces["redline/V2"].first_alarm_s
    assert first is not None and first >= ONSET_S
    assert traces["redline/V2"].extra["trip.P2"].any()
