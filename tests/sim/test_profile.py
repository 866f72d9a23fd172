"""The realistic profile: per-test variation drawn from the seed, held samples, throttle steps."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.channels import SECTIONS
from workbench.errors import WorkbenchError
from workbench.record import OperatingPoint
from workbench.sim import SimSpec, default_bench, simulate
from workbench.sim.profile import (
    RealisticRanges,
    ThrottleStep,
    draw_operating_point,
    draw_variation,
)

SHORT = {"duration_s": 3.0, "rate_hz": 500.0, "ignition_s": 1.0}


@pytest.fixture(scope="module")
def realistic():
    return simulate(SimSpec(test_id="R", seed=5, profile="realistic", **SHORT))


@pytest.fixture(scope="module")
def held():
    return simulate(SimSpec(test_id="R", seed=5, profile="realistic-held", **SHORT))


def test_variation_is_drawn_in_its_ranges_and_reproducible():
    bench, r = default_bench(), RealisticRanges()
    v = draw_variation("realistic", 11, bench)
    assert v is not None and v == draw_variation("realistic", 11, bench)
    assert v != draw_variation("realistic", 12, bench)
    assert draw_variation("ideal", 11, bench) is None
    for s in SECTIONS:
        assert abs(v.orifice_scale[s] - 1.0) <= r.orifice_spread
        assert abs(v.wall_scale[s] - 1.0) <= r.wall_spread
    assert len({round(x, 9) for x in v.orifice_scale.values()}) == len(SECTIONS)
    assert 59e5 <= v.supply_pa <= 61e5 and -1.5e5 <= v.supply_drift_pa <= -0.5e5
    assert 283.0 <= v.water_in_k <= 292.0
    assert all(0.1 <= tau <= 0.5 for tau in v.lag_s.values())
    assert set(v.lag_s) == {f"{s}.{sig}" for s in SECTIONS for sig in ("T_in", "T_out", "T_wall")}
    assert all(0.8 <= k <= 1.25 for k in v.noise_scale.values())
    assert all(0.2 <= abs(v.offsets[c]) <= 0.3 for c in v.lag_s)
    assert v.slow_rates_hz == {}
    op = draw_operating_point(4)
    assert 25.0 <= op.pc_bar <= 36.0 and 4.0 <= op.mr <= 4.8


def test_true_orifice_coefficient_is_the_varied_one(realistic):
    a_priori = default_bench().branch("V2").c_orifice
    true_c = realistic.params.branch("V2").c_orifice
    assert true_c != a_priori and abs(true_c / a_priori - 1.0) <= 0.03
    truth, internal = realistic.truth, realistic.internal
    k = (truth.t > -0.2) & (truth.t < 0.0)  # hydraulic steady state before ignition
    q = internal["V2.q_orifice"][k]
    dp = truth["V2.P1"][k] - truth["V2.P2"][k]
    c_seen = np.median(q**0.875 / np.sqrt(dp))
    assert c_seen == pytest.approx(true_c, rel=2e-3)
    assert realistic.record.meta.extra["profile"] == "realistic"


def test_supply_ripple_and_inlet_temperature_reach_the_truth(realistic):
    truth = realistic.truth
    k = (truth.t > -0.5) & (truth.t < 0.0)
    assert np.ptp(truth["V2.P1"][k]) > 0.05e5  # the 0.15 bar ripple through the inlet line
    v = draw_variation("realistic", 5, default_bench())
    assert v is not None
    assert truth["M.T_in"][0] == pytest.approx(v.water_in_k)


def test_held_profile_holds_slow_channels_at_their_rate(realistic, held):
    rec, fast = held.record, realistic.record
    assert rec.meta.extra["channel_rates_hz"]["V2.T_out"] == 100.0
    for name in ("V2.T_out", "V2.T_wall", "V2.Q", "M.T_in"):
        y = rec[name]
        np.testing.assert_array_equal(y[::5], fast[name][::5])  # fresh samples as acquired
        np.testing.assert_array_equal(y, np.repeat(y[::5], 5)[: y.size])
    np.testing.assert_array_equal(rec["V2.P2"], fast["V2.P2"])  # fast channels untouched


def test_throttle_step_moves_the_chamber_pressure():
    spec = SimSpec(
        test_id="S",
        duration_s=8.0,
        rate_hz=200.0,
        seed=2,
        profile="realistic",
        operating_point=OperatingPoint(28.0, 4.5),
        throttle=ThrottleStep(3.0, OperatingPoint(36.0, 4.5), ramp_s=1.0),
    )
    truth = simulate(spec).truth
    pc = truth["chamber.Pc"]
    assert np.median(pc[(truth.t > 2.0) & (truth.t < 3.0)]) == pytest.approx(28e5, rel=0.01)
    assert np.median(pc[(truth.t > 6.0) & (truth.t < 7.0)]) == pytest.approx(36e5, rel=0.01)


def test_bad_profile_and_step_are_refused():
    with pytest.raises(WorkbenchError, match="unknown profile 'real'"):
        simulate(SimSpec(profile="real", **SHORT))
    with pytest.raises(WorkbenchError, match="throttle step"):
        simulate(SimSpec(throttle=ThrottleStep(9.0, OperatingPoint(30.0, 4.5)), **SHORT))


def test_narrower_orifice_spread_is_an_option():
    spec = SimSpec(test_id="N", seed=9, profile="realistic",
                   ranges=RealisticRanges(orifice_spread=0.01), **SHORT)  # fmt: skip
    bench = default_bench()
    params = simulate(spec).params
    for s in SECTIONS:
        ratio = params.branch(s).c_orifice / bench.branch(s).c_orifice
        assert 0.99 <= ratio <= 1.01
