"""KF-P and KF-T against filterpy's ExtendedKalmanFilter driven with the same model,
discretisation and data; the discretisation against a stiff reference solution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from scipy.integrate import solve_ivp

from workbench.diag import build, default_settings
from workbench.diag.kernels import kfp_predict

# Agreement with filterpy: same equations evaluated in a different order (numpy matrices,
# matrix inverse of S, Joseph form): relative 1e-9 on states, 1e-7 on covariances.
RTOL_X, RTOL_P = 1e-9, 1e-7


class _EKF(ExtendedKalmanFilter):
    """filterpy EKF whose prediction is a given function (x, u, dt) -> x+."""

    def __init__(self, fx):
        super().__init__(dim_x=2, dim_z=1)
        self.fx = fx
        self.u_dt = None

    def predict_x(self, u=0):
        self.x = self.fx(self.x, *self.u_dt)


def _fx_kfp(b):
    def fx(x, q, p1, dt):
        # dP2/dt = -b q + d q^0.125 sqrt(P1 - P2), exponential Euler on the linearisation
        p2, d = x[0, 0], x[1, 0]
        su = math.sqrt(max(p1 - p2, 100.0))
        g = d * q**0.125
        f = -b * q + g * su
        a = -g / (2 * su)
        ph = (math.exp(a * dt) - 1) / a
        return np.array([[p2 + ph * f], [d]])

    return fx


def _jac_kfp(x, q, p1, dt, b, sig_q, sig_p1, qd):
    p2, d = x[0, 0], x[1, 0]
    su = math.sqrt(max(p1 - p2, 100.0))
    g = d * q**0.125
    a = -g / (2 * su)
    e = math.exp(a * dt)
    ph = (e - 1) / a
    F = np.array([[e, ph * q**0.125 * su], [0.0, 1.0]])
    g_q = ph * (-b + 0.125 * d * q**-0.875 * su)
    g_p1 = 1 - e
    Q = np.diag([(g_q * sig_q) ** 2 + (g_p1 * sig_p1) ** 2, qd * dt])
    return F, Q


def _plain_ekf(s, name, sec):
    """Settings that run the filter as a plain EKF: the reference window opens at start_s
    and never ends, so the parameter state is never frozen (the freeze is tested on its own
    in ``test_parameter_frozen_after_the_reference_window``)."""
    return s.with_section(name, sec, settle_max_s=0.0, ref_s=math.inf)


def _drive(ekf, x0, P0, z, R, steps):
    """Run filterpy over the samples; returns prior estimate, prior var, innovation, S, x1, P11."""
    ekf.x = np.array([[x0[0]], [x0[1]]])
    ekf.P = np.array(P0, dtype=float)
    ekf.R = np.array([[R]])
    out = np.full((len(z), 6), np.nan)
    out[0, 0], out[0, 1], out[0, 4], out[0, 5] = ekf.x[0, 0], ekf.P[0, 0], ekf.x[1, 0], ekf.P[1, 1]
    for i in range(1, len(z)):
        ekf.u_dt, F, Q = steps(i, ekf.x)
        ekf.F, ekf.Q = F, Q
        ekf.predict()
        prior_x, prior_p = ekf.x[0, 0], ekf.P[0, 0]
        ekf.update(np.array([z[i]]), lambda x: np.array([[1.0, 0.0]]), lambda x: x[:1])
        out[i] = prior_x, prior_p, ekf.y[0, 0], ekf.S[0, 0], ekf.x[1, 0], ekf.P[1, 1]
    return out


@pytest.mark.parametrize("rate_hz", [1000.0, 100.0])
def test_kfp_matches_filterpy(rate_hz, make_synth):
    rec = make_synth(n=int(6 * rate_hz), rate_hz=rate_hz, sections=("V2",), seed=2)
    s = _plain_ekf(default_settings(rate_hz), "KF-P", "V2")
    k = s.get("KF-P", "V2")
    tr = build("KF-P", "V2", s).run(rec)
    q, p1, p2, t = rec["V2.Q"], rec["V2.P1"], rec["V2.P2"], rec.t
    qd = (k.qd_rel * k.d0) ** 2
    ekf = _EKF(_fx_kfp(k.b))

    def steps(i, x):
        dt = t[i] - t[i - 1]
        F, Q = _jac_kfp(x, q[i], p1[i], dt, k.b, k.sigma_q, k.sigma_p1, qd)
        return (q[i], p1[i], dt), F, Q

    ref = _drive(ekf, (p2[0], k.d0), np.diag([k.sigma_p2**2, k.var_d0]), p2, k.sigma_p2**2, steps)
    np.testing.assert_allclose(tr.estimate, ref[:, 0], rtol=RTOL_X)
    np.testing.assert_allclose(tr.variance, ref[:, 1], rtol=RTOL_P)
    np.testing.assert_allclose(tr.residual[1:], ref[1:, 2], rtol=1e-6, atol=1e-6 * 5000)
    np.testing.assert_allclose(
        tr.normalised[1:], ref[1:, 2] / np.sqrt(ref[1:, 3]), rtol=1e-6, atol=1e-9
    )
    np.testing.assert_allclose(tr.extra["d"], ref[:, 4], rtol=RTOL_X)
    np.testing.assert_allclose(tr.extra["var_d"], ref[:, 5], rtol=RTOL_P)


def _fx_kft(rho_v):
    def fx(x, q, t_in, t_wall, dt):
        # dT2/dt = q (T_in - T2)/(rho V2) + H (T_wall - T2): exact for held inputs and H
        t2, h = x[0, 0], x[1, 0]
        a = q / rho_v
        lam = a + h
        e = math.exp(-lam * dt)
        t_eq = (a * t_in + h * t_wall) / lam
        return np.array([[t_eq + (t2 - t_eq) * e], [h]])

    return fx


@pytest.mark.parametrize("rate_hz", [1000.0, 100.0])
def test_kft_matches_filterpy(rate_hz, make_synth):
    rec = make_synth(n=int(10 * rate_hz), rate_hz=rate_hz, sections=("M",), seed=4)
    s = _plain_ekf(default_settings(rate_hz), "KF-T", "M")
    k = s.get("KF-T", "M")
    tr = build("KF-T", "M", s).run(rec)
    t = rec.t
    q, ti, tw, to = (rec[c] for c in ("M.Q", "M.T_in", "M.T_wall", "M.T_out"))
    fx = _fx_kft(k.rho_v2_kg)
    ekf = _EKF(fx)
    window = s.general  # build() arms from start_s to the end (no shutdown margin)
    assert t[0] < window.start_s < t[-1]  # both regimes of qh are exercised

    def steps(i, x):
        dt = t[i] - t[i - 1]
        u = (q[i], ti[i], tw[i], dt)

        # Jacobians by central differences of the independent fx (a different route from
        # the kernel's analytic derivatives)
        def col(j, eps):
            xp, xm = x.copy(), x.copy()
            xp[j, 0] += eps
            xm[j, 0] -= eps
            return (fx(xp, *u)[0, 0] - fx(xm, *u)[0, 0]) / (2 * eps)

        def dinput(j, eps):
            up, um = list(u), list(u)
            up[j] += eps
            um[j] -= eps
            return (fx(x, *up)[0, 0] - fx(x, *um)[0, 0]) / (2 * eps)

        F = np.array([[col(0, 1e-3), col(1, 1e-6)], [0.0, 1.0]])
        g = [dinput(0, 1e-6), dinput(1, 1e-3), dinput(2, 1e-3)]
        var_u = [k.sigma_q**2, k.sigma_t_in**2, k.sigma_t_wall**2]
        q00 = sum(gi * gi * v for gi, v in zip(g, var_u, strict=True)) + k.qt**2 * dt
        # H's random walk is fast until the first sample of the arming window, slow from the
        # next one (the reference window of the kernel's schedule; both covered here)
        qh = k.qh if window.start_s <= t[i - 1] < window.stop_s else k.qh_warmup
        return u, F, np.diag([q00, qh**2 * dt])

    ref = _drive(
        ekf, (to[0], k.h0), np.diag([k.sigma_t_out**2, k.var_h0]), to, k.sigma_t_out**2, steps
    )
    # finite-difference Jacobians: agreement to 1e-6 relative
    np.testing.assert_allclose(tr.estimate, ref[:, 0], rtol=1e-9)
    np.testing.assert_allclose(tr.variance, ref[:, 1], rtol=1e-5)
    np.testing.assert_allclose(tr.residual[1:], ref[1:, 2], atol=1e-6)
    np.testing.assert_allclose(tr.extra["H"], ref[:, 4], rtol=1e-6)
    np.testing.assert_allclose(tr.extra["var_H"], ref[:, 5], rtol=1e-5)


def _exact_p2(p2_0, d, q, p1, b, dt):
    sol = solve_ivp(
        lambda _t, y: [-b * q + d * q**0.125 * math.sqrt(max(p1 - y[0], 0.0))],
        (0.0, dt),
        [p2_0],
        method="Radau",
        rtol=1e-12,
        atol=1e-6,
    )
    return float(sol.y[0, -1])


@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_kfp_discretisation_stable_and_accurate(dt):
    """From 1 bar off equilibrium: exponential Euler stays within 5 % of the offset of the
    stiff reference after each step; explicit Euler overshoots (1 kHz) or diverges (100 Hz)."""
    b, q, p1 = 1000.0**2 / 3e-4, 1.2, 45e5
    c = q**0.875 / math.sqrt(15e5)
    d = b * c
    p2_eq = p1 - (b * q / (d * q**0.125)) ** 2
    p2_exp = p2_exact = p2_euler = p2_eq + 1e5
    for _ in range(10):
        p2_exp = kfp_predict(p2_exp, d, q, p1, b, dt)[0]
        p2_exact = _exact_p2(p2_exact, d, q, p1, b, dt)
        f = -b * q + d * q**0.125 * math.sqrt(max(p1 - p2_euler, 0.0))
        p2_euler = p2_euler + dt * f
        assert abs(p2_exp - p2_exact) < 0.05 * 1e5
        assert abs(p2_exp - p2_eq) <= abs(p2_exact - p2_eq) + 0.05 * 1e5
    assert abs(p2_exp - p2_eq) < 1.0  # settled (time constant 0.76 ms)
    if dt == 1e-2:  # |1 + A dt| = 12: explicit Euler is useless at 100 Hz
        assert abs(p2_euler - p2_eq) > 1e4
    # at equilibrium the step is exact for any dt
    assert kfp_predict(p2_eq, d, q, p1, b, 0.05)[0] == pytest.approx(p2_eq, abs=1e-6)


@pytest.mark.parametrize(("name", "sec", "x1"), [("KF-P", "V2", "d"), ("KF-T", "M", "H")])
def test_parameter_frozen_after_the_reference_window(name, sec, x1, make_synth):
    """Once armed, d (KF-P) and H (KF-T) stay at the test's reference, the mean of their
    estimate over the reference window, with zero variance: no state can follow a
    persistent failure away."""
    rec = make_synth(n=12_000, rate_hz=1000.0, sections=(sec,), seed=3)
    s = default_settings(1000.0)
    tr = build(name, sec, s).run(rec)
    k = s.get(name, sec)
    t_arm = float(tr.info["armed_at_s"])
    after = rec.t >= t_arm
    assert after.sum() > 1000
    est = tr.extra[x1]
    assert np.all(est[after] == tr.info["reference"])
    assert np.all(tr.extra[f"var_{x1}"][after] == 0.0)
    window = (rec.t < t_arm) & (rec.t >= t_arm - k.ref_s)
    # the reference is the mean of the estimate over the window (to the sample at its ends)
    np.testing.assert_allclose(tr.info["reference"], np.mean(est[window]), rtol=1e-4)
