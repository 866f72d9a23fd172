"""Speed of the diagnosers.

Prints, for a simulated 150 s x 1 kHz test (5 branches):
- the batch time of all diagnosers (PI, KF-P, KF-T, redlines, with their CUSUMs) on all
  five branches (best of several runs, compiled kernels cached);
- the same diagnosers driven sample by sample through filterpy (``ExtendedKalmanFilter``
  for KF-P and KF-T, ``KalmanFilter`` as the RLS of PI, CUSUM and redlines as Python loops),
  timed on a slice of the test and scaled to the full test, and the ratio;
- the streaming cost per sample per branch (all four diagnosers' ``update``).

With ``--false-alarms N`` it instead checks the false-alarm design on nominal data: calibrates
on two simulated nominal 150 s tests and prints, over N further ones, the alarms observed per
residual beside the expected number (Siegmund's ARL on the long-run sigma).

Usage: ``python benchmarks/diagnose.py [--filterpy-seconds 10] [--false-alarms 3]``
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter, KalmanFilter

from workbench.channels import SECTIONS
from workbench.diag import build, calibrate, default_names, run_diagnosers
from workbench.record import TestRecord


def simulated_test(duration_s: float = 148.0) -> TestRecord:
    from workbench.sim import SimSpec, simulate

    return simulate(SimSpec(test_id="B1", duration_s=duration_s, seed=1)).record


def best_of(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


class _EKF(ExtendedKalmanFilter):
    def __init__(self, fx):
        super().__init__(dim_x=2, dim_z=1)
        self.fx, self.u = fx, ()

    def predict_x(self, u=0):
        self.x = self.fx(self.x, *self.u)


def _cusum(s, r, mu0, delta, lam):
    s[0] = max(s[0] + r - mu0 - delta, 0.0)
    s[1] = max(s[1] - r + mu0 - delta, 0.0)
    return s[0] > lam * delta or s[1] > lam * delta


def filterpy_branch(rec: TestRecord, sec: str, settings) -> int:
    """The four diagnosers of one branch, sample by sample, with filterpy; returns #flags."""
    H = np.array([[1.0, 0.0]])
    kp, kt, pi = settings.get("KF-P", sec), settings.get("KF-T", sec), settings.get("PI", sec)
    red = settings.get("redline", sec)
    q, p1, p2 = rec[f"{sec}.Q"], rec[f"{sec}.P1"], rec[f"{sec}.P2"]
    ti, tw, to = rec[f"{sec}.T_in"], rec[f"{sec}.T_wall"], rec[f"{sec}.T_out"]
    t = rec.t

    def fx_p(x, qq, pp1, dt):
        su = math.sqrt(max(pp1 - x[0, 0], 100.0))
        g = x[1, 0] * qq**0.125
        a = -g / (2 * su)
        return np.array([[x[0, 0] + math.expm1(a * dt) / a * (-kp.b * qq + g * su)], [x[1, 0]]])

    def fx_t(x, qq, tin, twall, dt):
        a = qq / kt.rho_v2_kg
        lam = a + x[1, 0]
        teq = (a * tin + x[1, 0] * twall) / lam
        return np.array([[teq + (x[0, 0] - teq) * math.exp(-lam * dt)], [x[1, 0]]])

    ekf_p, ekf_t = _EKF(fx_p), _EKF(fx_t)
    ekf_p.x, ekf_p.P, ekf_p.R = (
        np.array([[p2[0]], [kp.d0]]),
        np.diag([kp.sigma_p2**2, kp.var_d0]),
        kp.sigma_p2**2,
    )
    ekf_t.x, ekf_t.P, ekf_t.R = (
        np.array([[to[0]], [kt.h0]]),
        np.diag([kt.sigma_t_out**2, kt.var_h0]),
        kt.sigma_t_out**2,
    )
    rls = KalmanFilter(dim_x=1, dim_z=1)
    rls.x, rls.P, rls.R = np.array([[pi.c0]]), np.array([[pi.v0]]), pi.sigma_y**2
    s_p, s_t, s_c = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    lo = [red.limits(x)[0] for x in ("P1", "P2", "Q", "T_in", "T_out", "T_wall")]
    hi = [red.limits(x)[1] for x in ("P1", "P2", "Q", "T_in", "T_out", "T_wall")]
    flags = 0
    for i in range(1, t.size):
        dt = t[i] - t[i - 1]
        # KF-P
        x = ekf_p.x
        su = math.sqrt(max(p1[i] - x[0, 0], 100.0))
        g = x[1, 0] * q[i] ** 0.125
        a = -g / (2 * su)
        e = math.exp(a * dt)
        ph = math.expm1(a * dt) / a
        ekf_p.F = np.array([[e, ph * q[i] ** 0.125 * su], [0.0, 1.0]])
        gq = ph * (-kp.b + 0.125 * x[1, 0] * q[i] ** -0.875 * su)
        ekf_p.Q = np.diag(
            [(gq * kp.sigma_q) ** 2 + ((1 - e) * kp.sigma_p1) ** 2, (kp.qd_rel * kp.d0) ** 2 * dt]
        )
        ekf_p.u = (q[i], p1[i], dt)
        ekf_p.predict()
        ekf_p.update(np.array([p2[i]]), lambda _x: H, lambda x: x[:1])
        flags += _cusum(s_p, ekf_p.y[0, 0], kp.mu0, kp.delta, kp.lambda_)
        # KF-T (exact step of the linear T2 equation, analytic Jacobian)
        x = ekf_t.x
        a_q = q[i] / kt.rho_v2_kg
        lam = a_q + x[1, 0]
        e = math.exp(-lam * dt)
        ph = -math.expm1(-lam * dt) / lam
        src = a_q * ti[i] + x[1, 0] * tw[i]
        dh = -dt * e * x[0, 0] + (dt * e - ph) / lam * src + ph * tw[i]
        ekf_t.F = np.array([[e, dh], [0.0, 1.0]])
        ekf_t.Q = np.diag([kt.qt**2 * dt, kt.qh**2 * dt])
        ekf_t.u = (q[i], ti[i], tw[i], dt)
        ekf_t.predict()
        ekf_t.update(np.array([to[i]]), lambda _x: H, lambda x: x[:1])
        flags += _cusum(s_t, ekf_t.y[0, 0], kt.mu0, kt.delta, kt.lambda_)
        # PI: RLS as a scalar Kalman filter (P- = P / lambda_f through Q)
        if t[i] >= settings.general.start_s and p1[i] > p2[i]:
            lam_f = math.exp(-dt / pi.memory_s)
            rls.Q = rls.P * (1.0 / lam_f - 1.0)
            rls.predict()
            rls.update(np.array([[q[i]]]), H=np.array([[q[i] ** 0.125 * math.sqrt(p1[i] - p2[i])]]))
            flags += _cusum(s_c, rls.x[0, 0] - pi.c_ref, pi.mu0, pi.delta, pi.lambda_)
        # redlines
        for j, v in enumerate((p1[i], p2[i], q[i], ti[i], to[i], tw[i])):
            flags += v < lo[j] or v > hi[j]
    return flags


def streaming_us_per_sample(rec: TestRecord, settings, n: int = 20_000) -> float:
    sec = "V2"
    i0 = int(np.searchsorted(rec.t, 5.0))
    chans = [c for c in rec.channels if c.startswith(f"{sec}.")]
    rows = [rec.channels.index(c) for c in chans]
    samples = [dict(zip(chans, rec.data[rows, i].tolist(), strict=True)) for i in range(i0, i0 + n)]
    times = rec.t[i0 : i0 + n].tolist()
    diags = [build(name, sec, settings) for name in settings.diagnosers]
    for d in diags:  # warm up
        d.update(times[0], samples[0])

    def go():
        for d in diags:
            d.reset()
        for t_s, smp in zip(times, samples, strict=True):
            for d in diags:
                d.update(t_s, smp)

    return best_of(go, 3) / n * 1e6


def false_alarm_check(n_tests: int) -> None:
    from workbench.diag import calibration_report
    from workbench.sim import SimSpec, simulate

    recs = [
        simulate(SimSpec(test_id=f"N{i}", duration_s=148.0, seed=500 + i)).record
        for i in range(2 + n_tests)
    ]
    settings = calibrate(recs[:2])
    rows = [r for r in calibration_report(recs[2:], settings) if not r["key"].startswith("red")]
    for r in rows:
        print(
            f"{r['key']:<9} expected {r['expected'] * r['tests']:.3f}  observed "
            f"{r['observed'] * r['tests']:.0f}  (over {r['tests']} nominal tests)"
        )
    exp = sum(r["expected"] * r["tests"] for r in rows)
    obs = sum(r["observed"] * r["tests"] for r in rows)
    print(
        f"all {len(rows)} residuals, {n_tests} nominal 150 s tests: expected {exp:.2f} false "
        f"alarms, observed {obs:.0f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--filterpy-seconds",
        type=float,
        default=10.0,
        help="length of the slice timed through filterpy [s] (scaled to the test)",
    )
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--false-alarms",
        type=int,
        default=0,
        metavar="N",
        help="check the false-alarm design on N nominal 150 s tests instead",
    )
    args = ap.parse_args()
    if args.false_alarms:
        false_alarm_check(args.false_alarms)
        return
    rec = simulated_test()
    settings = calibrate([rec])
    print(
        f"test: {rec.n_samples} samples ({rec.duration_s:.0f} s at "
        f"{rec.sample_rate_hz:.0f} Hz), {len(SECTIONS)} branches, "
        f"diagnosers {list(default_names())}"
    )
    run_diagnosers(rec, settings)  # compile / load the cache
    batch_s = best_of(lambda: run_diagnosers(rec, settings), args.repeat)
    one_s = best_of(lambda: run_diagnosers(rec, settings, workers=1), args.repeat)
    print(
        f"batch, all diagnosers x 5 branches: {batch_s:.3f} s  (goal <= 0.25 s; threads, "
        f"kernels release the GIL); one thread: {one_s:.3f} s"
    )
    part = rec.slice_time(5.0, 5.0 + args.filterpy_seconds)  # steady state (flow > 0)
    t0 = time.perf_counter()
    for sec in SECTIONS:
        filterpy_branch(part, sec, settings)
    fp_part = time.perf_counter() - t0
    fp_s = fp_part * rec.n_samples / part.n_samples
    print(
        f"filterpy, sample by sample: {fp_part:.2f} s for {part.n_samples} samples x 5 "
        f"branches -> {fp_s:.1f} s for the test (scaled)"
    )
    print(
        f"speed-up over filterpy: {fp_s / batch_s:.0f} x  (goal >= 100 x); one thread: "
        f"{fp_s / one_s:.0f} x"
    )
    us = streaming_us_per_sample(rec, settings)
    print(
        f"streaming update, all 4 diagnosers on one branch: {us:.1f} us per sample per "
        f"branch  (goal <= 20 us)"
    )


if __name__ == "__main__":
    main()
