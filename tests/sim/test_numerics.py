"""Integrator convergence, cross-check against SciPy's BDF, reproducibility, any sample rate."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from workbench.record import Fault
from workbench.sim import SimSpec, simulate
from workbench.sim.reference import solve_reference

#: a short test through every regime: water on, ignition ramp, quick L3 and L1 faults
SPEC = SimSpec(
    duration_s=5.0,
    noise=False,
    faults=(Fault("L3", "V2", 3.0, 0.01, 0.5), Fault("L1", "GH2", 3.5, 0.01, 0.3)),
)


def max_rel_diff(a, b):
    """Largest sample-wise difference of two truth records, per channel, relative to the
    channel's largest magnitude."""
    out = {}
    for name in a.channels:
        x, y = a[name], b[name]
        out[name] = float(np.max(np.abs(x - y)) / max(np.max(np.abs(x)), 1e-12))
    return out


@pytest.fixture(scope="module")
def base():
    return simulate(SPEC)


def test_halving_the_step_changes_outputs_by_less_than_0p1_percent(base):
    half = simulate(replace(SPEC, max_step_s=SPEC.max_step_s / 2))
    assert half.spec.substeps == 2 * base.spec.substeps
    diffs = max_rel_diff(base.truth, half.truth)
    assert max(diffs.values()) < 1e-3, max(diffs.items(), key=lambda kv: kv[1])
    assert max(diffs.values()) > 0.0  # the step does matter, a little


def test_tolerance_does_not_matter_once_newton_converges(base):
    loose = simulate(replace(SPEC, newton_tol=1e-6))
    tight = simulate(replace(SPEC, newton_tol=1e-13))
    assert max(max_rel_diff(base.truth, loose.truth).values()) < 1e-3
    assert max(max_rel_diff(base.truth, tight.truth).values()) < 1e-9
    assert base.newton_failures == loose.newton_failures == tight.newton_failures == 0


def test_agrees_with_scipy_bdf(base):
    ref = solve_reference(SPEC, rtol=1e-7)
    for name, values in ref.items():
        ours = base.truth[name]
        err = np.max(np.abs(ours - values)) / np.max(np.abs(values))
        assert err < 1e-3, (name, err)


def test_same_seed_same_record_bit_for_bit():
    spec = SimSpec(
        duration_s=2.0,
        rate_hz=500.0,
        seed=42,
        faults=(Fault("dropout", "V2", 1.0, 0.0, 0.1, channel="V2.Q"),),
    )
    a, b = simulate(spec), simulate(spec)
    assert a.record.equals(b.record)
    c = simulate(replace(spec, seed=43))
    assert not np.array_equal(a.record["V2.P2"], c.record["V2.P2"])
    assert np.array_equal(a.truth.data, c.truth.data)  # the seed drives the sensors only


@pytest.mark.parametrize("rate_hz", [37.0, 100.0, 2500.0])
def test_any_sample_rate_gives_the_same_physics(rate_hz):
    spec = SimSpec(
        duration_s=4.0, rate_hz=rate_hz, noise=False, faults=(Fault("L2", "V2", 2.0, 0.01, 0.3),)
    )
    res = simulate(spec)
    ref = simulate(replace(spec, rate_hz=1000.0))
    assert res.record.sample_rate_hz == pytest.approx(rate_hz)
    k = np.searchsorted(ref.truth.t, res.truth.t[-1] - 1e-9)
    for name in ("V2.P2", "V2.Q", "V2.T_out", "V2.T_wall", "chamber.Pc"):
        assert res.truth[name][-1] == pytest.approx(ref.truth[name][k], rel=1e-3)
