"""Diagnosers on simulated tests (workbench.sim): detection, isolation, false alarms."""

from __future__ import annotations

import pytest

from workbench.diag import calibrate, run_diagnosers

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


@pytest.mark.parametrize("transient_s", [0.01, 2.0])
def test_kft_on_l1_as_measured(transient_s, simulate_fault, sim_settings):
    """Measured (docs/diagnosers.md): T_wall is an input of Eq. 11, so the simulated L1 keeps
    the thermal balance consistent. With calibrated settings KF-T at most blips on the quick
    L1 (a few samples on one branch, within 1 s of onset: the lag between the wall
    thermocouple and the water probes) and stays silent on the slow one. The redlines flag
    the wall temperature."""
    rec = simulate_fault("L1", transient_s, 0.5, ONSET_S)
    traces = _by_key(run_diagnosers(rec, sim_settings, diagnosers=["KF-T", "redline"]))
    kft = [traces[f"KF-T/{s}"] for s in ("M", "V1", "V2", "V3", "T")]
    if transient_s == 2.0:
        assert not any(tr.flag.any() for tr in kft)
    for tr in kft:
        assert tr.flag.mean() < 0.005  # no sustained detection
        if tr.first_alarm_s is not None:
            assert ONSET_S <= tr.first_alarm_s <= ONSET_S + 1.0
    assert traces["redline/V2"].first_alarm_s is not None
    assert traces["redline/V2"].first_alarm_s > ONSET_S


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
