"""PI against closed-form weighted least squares; CUSUM against a plain loop; the ARL design
against Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from workbench.diag import build, default_settings
from workbench.diag.cusum import (
    arl_two_sided,
    cusum_update,
    design_lambda,
    expected_false_alarms,
    long_run_sigma,
    siegmund_arl,
)


@pytest.mark.parametrize("memory_s", [0.5, math.inf])
def test_pi_equals_closed_form_weighted_least_squares(memory_s, make_synth):
    rec = make_synth(n=8000, sections=("V2",), seed=9)
    s = default_settings().with_section("PI", "V2", memory_s=memory_s).with_general(start_s=1.0)
    p = s.get("PI", "V2")
    tr = build("PI", "V2", s).run(rec)
    q, p1, p2 = rec["V2.Q"], rec["V2.P1"], rec["V2.P2"]
    # the RLS runs from the first sample (it settles before the arming); the residual is
    # against the archive's c_ref until the test's own reference is identified
    armed = np.arange(rec.n_samples)
    t_arm = float(tr.info["armed_at_s"])
    h_all = q**0.125 * np.sqrt(p1 - p2)
    r = p.sigma_y**2
    lam = math.exp(-1e-3 / memory_s)
    for n_used in (1, 10, 500, armed.size):
        idx = armed[:n_used]
        h, y = h_all[idx], q[idx]
        w = lam ** np.arange(n_used - 1, -1, -1)  # lambda^(N-k)
        info = lam ** (n_used - 1) / p.v0 + np.sum(w * h * h) / r
        c = (lam ** (n_used - 1) * p.c0 / p.v0 + np.sum(w * h * y) / r) / info
        last = idx[-1]
        assert tr.estimate[last] == pytest.approx(c, rel=1e-10)
        assert tr.variance[last] == pytest.approx(1.0 / info, rel=1e-8)
        ref = p.c_ref if rec.t[last] <= t_arm else float(tr.info["reference"])
        assert tr.residual[last] == pytest.approx(c - ref, abs=1e-12)


def _cusum_python(r, mu0, delta, lam, persist_s, dt):
    s1 = s2 = above = 0.0
    out = []
    for x in r:
        s1 = max(s1 + x - mu0 - delta, 0.0)
        s2 = max(s2 - x + mu0 - delta, 0.0)
        crossed = s1 > lam * delta or s2 > lam * delta
        above = above + dt if crossed else 0.0
        out.append((s1, s2, crossed and above >= persist_s))
    return out


@pytest.mark.parametrize("persist_s", [0.0, 0.004])
def test_cusum_kernel_equals_plain_loop(persist_s):
    rng = np.random.default_rng(1)
    r = rng.normal(0.0, 1.0, 5000) + np.where(np.arange(5000) > 3000, 0.8, 0.0)
    state = np.zeros(4)
    ref = _cusum_python(r, 0.1, 0.5, 4.0, persist_s, 1e-3)
    for i, x in enumerate(r):
        flag = cusum_update(state, 0, float(x), 0.1, 0.5, 4.0, persist_s, 1e-3)
        assert (state[0], state[1], flag) == ref[i]
    assert all(f for *_, f in ref[3300:])  # the 0.8 sigma shift is flagged and stays flagged


@njit(cache=True)
def _run_lengths(x: np.ndarray, k: float, h: float) -> np.ndarray:
    """Two-sided CUSUM restarted after each alarm; the run lengths [samples]."""
    out = np.empty(x.size, np.int64)
    n_out, s1, s2, start = 0, 0.0, 0.0, 0
    for i in range(x.size):
        s1 = max(s1 + x[i] - k, 0.0)
        s2 = max(s2 - x[i] - k, 0.0)
        if s1 > h or s2 > h:
            out[n_out] = i - start + 1
            n_out += 1
            s1 = s2 = 0.0
            start = i + 1
    return out[:n_out]


def test_siegmund_arl_against_monte_carlo_white():
    rng = np.random.default_rng(2)
    x = rng.normal(size=4_000_000)
    for k, h in ((0.5, 4.0), (1.0, 2.0)):
        mc = _run_lengths(x, k, h).mean()
        assert arl_two_sided(k, h / k, 1.0) == pytest.approx(mc, rel=0.08)


def test_paper_setting_raises_many_false_alarms_per_firing():
    """The paper's setting delta = sigma, lambda = 2 on white noise alarms every few hundred
    samples: dozens of false alarms in a 145 s firing at 1 kHz."""
    arl = arl_two_sided(1.0, 2.0, 1.0)
    assert 50 < arl < 500
    assert expected_false_alarms(1.0, 2.0, 1.0, 1000.0, 145.0) > 100


def test_autocorrelation_correction_on_ar1():
    """AR(1) residual (phi = 0.8): the long-run sigma tends to sigma sqrt((1+phi)/(1-phi)).
    Siegmund's ARL on the long-run sigma is conservative (it predicts more false alarms than
    happen: Monte Carlo run lengths are 1-30 x longer) and has the right growth with lambda;
    the white-noise formula on the plain sigma is wrong by orders of magnitude the other way."""
    rng = np.random.default_rng(3)
    phi, n = 0.8, 4_000_000
    e = rng.normal(size=n) * math.sqrt(1 - phi**2)  # unit marginal variance
    x = _ar1(e, phi, np.zeros(n))
    slr = long_run_sigma(x[:200_000])
    assert slr == pytest.approx(math.sqrt((1 + phi) / (1 - phi)), rel=0.1)
    mc = {lam: _run_lengths(x, 1.0, lam).mean() for lam in (8.0, 16.0)}
    pred = {lam: arl_two_sided(1.0, lam, slr) for lam in (8.0, 16.0)}
    for lam in mc:
        assert pred[lam] <= mc[lam] <= 30 * pred[lam]
        assert arl_two_sided(1.0, lam, 1.0) > 100 * mc[lam]
    growth_mc, growth_pred = mc[16.0] / mc[8.0], pred[16.0] / pred[8.0]
    assert growth_pred == pytest.approx(growth_mc, rel=0.3)


@njit(cache=True)
def _ar1(e: np.ndarray, phi: float, x: np.ndarray) -> np.ndarray:
    x[0] = e[0]
    for i in range(1, e.size):
        x[i] = phi * x[i - 1] + e[i]
    return x


def test_design_lambda_meets_target():
    for slr in (1.0, 3.0, 20.0):
        lam = design_lambda(1.0, slr, 1000.0, 145.0, 0.05)
        assert expected_false_alarms(1.0, lam, slr, 1000.0, 145.0) <= 0.05 * (1 + 1e-9)
        assert expected_false_alarms(1.0, lam * 0.99, slr, 1000.0, 145.0) > 0.05
    assert design_lambda(1.0, 1.0, 1.0, 1.0, 10.0) == 2.0  # never below the paper's lambda
    # an uncertain mu0 needs a higher threshold
    assert design_lambda(1.0, 1.0, 1000.0, 145.0, 0.05, offset=0.3) > design_lambda(
        1.0, 1.0, 1000.0, 145.0, 0.05
    )
    assert siegmund_arl(0.0, 3.0) == pytest.approx(4.166**2)


@given(
    r=st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=200),
    mu0=st.floats(-1.0, 1.0),
    delta=st.floats(0.01, 2.0),
    lam=st.floats(0.0, 20.0),
    persist_n=st.integers(0, 5),
)
@settings(max_examples=200, deadline=None)
def test_cusum_kernel_equals_plain_loop_property(r, mu0, delta, lam, persist_n):
    dt = 1e-3
    persist_s = persist_n * dt * 0.999  # n samples above (float-safe)
    ref = _cusum_python(r, mu0, delta, lam, persist_s, dt)
    state = np.zeros(4)
    for x, (s1, s2, flag) in zip(r, ref, strict=True):
        got = cusum_update(state, 0, x, mu0, delta, lam, persist_s, dt)
        assert state[0] == s1 and state[1] == s2 and got == flag


def test_pi_forgets_over_skipped_samples(make_synth):
    """A dropout does not slow the forgetting: after a gap the prior weight has decayed by
    exp(-gap / memory_s), as if the samples had been there."""
    rec = make_synth(n=6000, sections=("V2",), seed=9)
    s = default_settings().with_section("PI", "V2", memory_s=0.5).with_general(start_s=1.0)
    data = rec.data.copy()
    j = rec.channels.index("V2.Q")
    data[j, 4000:4500] = np.nan
    from workbench.record import TestRecord

    holes = TestRecord(rec.t, data, rec.channels)
    tr = build("PI", "V2", s).run(holes)
    p = s.get("PI", "V2")
    q, p1, p2 = holes["V2.Q"], holes["V2.P1"], holes["V2.P2"]
    lam = math.exp(-1e-3 / 0.5)
    idx = np.flatnonzero(np.isfinite(q))  # the RLS runs from the first sample
    n = np.rint((rec.t[idx] - rec.t[idx[0]]) / 1e-3).astype(int)  # sample clock
    w = lam ** (n[-1] - n)
    h = q[idx] ** 0.125 * np.sqrt(p1[idx] - p2[idx])
    r = p.sigma_y**2
    info = lam ** n[-1] / p.v0 + np.sum(w * h * h) / r
    c = (lam ** n[-1] * p.c0 / p.v0 + np.sum(w * h * q[idx]) / r) / info
    assert tr.estimate[-1] == pytest.approx(c, rel=1e-9)
