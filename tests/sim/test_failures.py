"""Failure signatures (docs/model.md) on the noise-free truth, and their transients."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.channels import BRANCH_SIGNALS, SECTIONS
from workbench.record import Fault
from workbench.sim import SimSpec, simulate
from workbench.sim.analysis import settling_time_s, window_mean

ONSET_S = 8.0
WATER_HYDRAULICS = ("P1", "P2", "Q")


def after_before(nominal, faulty, channel):
    """(value with the fault, value without) over the same late steady window."""
    return (
        window_mean(faulty.truth, channel, 11.0, 13.0),
        window_mean(nominal.truth, channel, 11.0, 13.0),
    )


def rel_change(nominal, faulty, channel):
    a, b = after_before(nominal, faulty, channel)
    return (a - b) / b


def test_truth_carried_in_metadata(l3_max):
    assert l3_max.record.meta.nominal is False
    assert l3_max.record.meta.faults == (Fault("L3", "V2", ONSET_S, 0.01, 0.5),)
    assert l3_max.truth.meta == l3_max.record.meta


def test_l1_heats_walls_and_water_but_not_the_hydraulics(nominal, l1_max):
    assert rel_change(nominal, l1_max, "chamber.MR") > 0.9  # GH2 flow halved: MR ~ doubles
    assert rel_change(nominal, l1_max, "GH2.Q") < -0.45
    gas = [window_mean(r.internal, "chamber.T_ad", 11.0, 13.0) for r in (nominal, l1_max)]
    assert gas[1] > gas[0] + 200.0  # combustion temperature rises
    for s in SECTIONS:
        assert rel_change(nominal, l1_max, f"{s}.T_wall") > 0.05
        rise = [window_mean(r.truth, f"{s}.T_out", 11.0, 13.0) - 288.0 for r in (nominal, l1_max)]
        assert rise[1] > 1.1 * rise[0]
        for sig in WATER_HYDRAULICS:
            assert abs(rel_change(nominal, l1_max, f"{s}.{sig}")) < 0.002


def test_l1_low_still_moves_temperatures():
    base = simulate(SimSpec(duration_s=12.0, noise=False))
    low = simulate(
        SimSpec(duration_s=12.0, noise=False, faults=(Fault("L1", "GH2", 6.0, 0.01, 0.1),))
    )
    w_base = window_mean(base.truth, "V2.T_wall", 10.0, 11.0)
    w_low = window_mean(low.truth, "V2.T_wall", 10.0, 11.0)
    assert w_low - w_base > 5.0  # K, far above the 0.3 K sensor noise


def test_l2_obstruction_moves_v2_the_right_way(nominal, l2_max):
    rc = lambda sig: rel_change(nominal, l2_max, f"V2.{sig}")  # noqa: E731
    assert rc("Q") < -0.2  # less flow through the smaller outlet
    assert rc("P2") > 0.3  # pressure builds up upstream of the obstruction
    assert rc("P1") > 0.1
    assert rc("T_out") > 0.03  # less water carries the same heat
    assert rc("T_wall") > 0.05
    # P2 rises more than P1: the orifice drop P1 - P2 falls with the flow
    a1, b1 = after_before(nominal, l2_max, "V2.P1")
    a2, b2 = after_before(nominal, l2_max, "V2.P2")
    assert (a1 - a2) < (b1 - b2)


def test_l3_leak_moves_v2_the_right_way(nominal, l3_max):
    rc = lambda sig: rel_change(nominal, l3_max, f"V2.{sig}")  # noqa: E731
    assert rc("Q") > 0.2  # the inlet flowmeter sees the leak on top of the branch flow
    assert rc("P1") < -0.1  # cavity 1 drains
    assert rc("P2") < -0.1
    assert rc("T_out") > 0.005  # less water through cavity 2
    q_or = [window_mean(r.internal, "V2.q_orifice", 11.0, 13.0) for r in (nominal, l3_max)]
    assert q_or[1] < 0.9 * q_or[0]


@pytest.mark.parametrize("fixture", ["l2_max", "l3_max"])
def test_l2_l3_barely_touch_other_branches(request, nominal, fixture):
    faulty = request.getfixturevalue(fixture)
    for s in SECTIONS:
        if s == "V2":
            continue
        for sig in BRANCH_SIGNALS:
            assert abs(rel_change(nominal, faulty, f"{s}.{sig}")) < 1e-4
    assert abs(rel_change(nominal, faulty, "chamber.Pc")) < 1e-9


@pytest.mark.parametrize(("kind", "section"), [("L2", "V2"), ("L3", "V2")])
def test_quick_transient_completes_in_about_10_ms(kind, section):
    res = simulate(
        SimSpec(
            duration_s=ONSET_S + 4.0,
            noise=False,
            faults=(Fault(kind, section, ONSET_S, 0.01, 0.5),),
        )
    )
    for ch in ("V2.P1", "V2.P2", "V2.Q"):
        t90 = settling_time_s(res.truth, ch, ONSET_S, share=0.9, after=(2.5, 3.0))
        assert 0.005 <= t90 <= 0.02, (ch, t90)


@pytest.mark.parametrize(("kind", "section"), [("L2", "V2"), ("L3", "V2")])
def test_slow_transient_takes_about_2_s(kind, section):
    res = simulate(
        SimSpec(
            duration_s=ONSET_S + 5.0,
            rate_hz=200.0,
            noise=False,
            faults=(Fault(kind, section, ONSET_S, 2.0, 0.5),),
        )
    )
    for ch in ("V2.P2", "V2.Q"):
        t90 = settling_time_s(res.truth, ch, ONSET_S, share=0.9, after=(4.0, 4.5))
        t10 = settling_time_s(res.truth, ch, ONSET_S, share=0.1, after=(4.0, 4.5))
        assert 1.6 <= t90 <= 2.05, (ch, t90)
        assert 0.1 <= t10 <= 0.4, (ch, t10)


def test_intensities_are_ordered():
    leaks = []
    for intensity in (0.1, 0.3, 0.5):
        res = simulate(
            SimSpec(
                duration_s=6.0,
                rate_hz=100.0,
                noise=False,
                faults=(Fault("L3", "V2", 4.0, 0.01, intensity),),
            )
        )
        leaks.append(window_mean(res.internal, "V2.q_leak", 5.0, 6.0))
    assert leaks[0] < leaks[1] < leaks[2]
    # the leak orifice diverts `intensity` x q_nom at the design P1; P1 falls, so a bit less
    np.testing.assert_array_less(leaks, [0.1 * 1.2, 0.3 * 1.2, 0.5 * 1.2])
    assert leaks[0] > 0.9 * 0.1 * 1.2
