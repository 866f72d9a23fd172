"""Time to simulate one firing test, against SciPy ``solve_ivp(method="BDF")`` on the same model.

Usage: ``python benchmarks/simulate.py [--duration 150] [--rate 1000] [--baseline-duration 10]``

Prints (1) the wall time of :func:`workbench.sim.simulate` for one ``--duration`` s test at
``--rate`` Hz (integration + sensors, best of 3 after a warm-up that compiles the kernels);
(2) the same for the integrator alone; (3) the largest change of the sampled truth when the
sub-step is halved; (4) the SciPy BDF baseline (sparse finite-difference
Jacobian, rtol 1e-6, same right-hand side compiled with numba) on a ``--baseline-duration`` s
test and the ratio against our integrator on that same test, and their largest difference.
One core: run with ``NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from workbench.record import Fault
from workbench.sim import SimSpec, default_bench, simulate
from workbench.sim.reference import solve_reference
from workbench.sim.simulator import integrate_truth


def best_of(n: int, fn) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=150.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--baseline-duration", type=float, default=None)
    args = ap.parse_args()
    if args.baseline_duration is None:
        args.baseline_duration = args.duration

    faults = (Fault("L3", "V2", 0.5 * args.duration, 0.01, 0.5),)
    spec = SimSpec(duration_s=args.duration, rate_hz=args.rate, seed=1, faults=faults)
    bench = default_bench()
    simulate(replace(spec, duration_s=1.0, faults=()))  # compile / load the numba cache
    n_samples = spec.n_samples
    t_sim = best_of(3, lambda: simulate(spec, bench))
    t_int = best_of(3, lambda: integrate_truth(spec, bench))
    print(
        f"simulate(): {args.duration:g} s test at {args.rate:g} Hz "
        f"({n_samples} samples x 36 channels, {spec.substeps} sub-steps/sample): "
        f"{t_sim:.3f} s (integrator alone {t_int:.3f} s); goal < 5 s"
    )

    # convergence on the same test: half the sub-step
    truth, _, _, _ = integrate_truth(replace(spec, noise=False), bench)
    half, _, _, _ = integrate_truth(
        replace(spec, noise=False, max_step_s=spec.max_step_s / 2), bench
    )
    scale = np.maximum(np.max(np.abs(truth), axis=1, keepdims=True), 1e-12)
    change = float(np.max(np.abs(half - truth) / scale))
    print(
        f"convergence: halving the sub-step changes the sampled truth by at most "
        f"{100 * change:.4f} % of a channel's range (goal < 0.1 %)"
    )

    short = SimSpec(
        duration_s=args.baseline_duration,
        rate_hz=args.rate,
        noise=False,
        faults=(Fault("L3", "V2", 0.5 * args.baseline_duration, 0.01, 0.5),),
    )
    t_ours = best_of(3, lambda: integrate_truth(short, bench))
    solve_reference(replace(short, duration_s=0.5), bench, rtol=1e-6)  # warm the numba RHS
    t0 = time.perf_counter()
    ref = solve_reference(short, bench, rtol=1e-6)
    t_ref = time.perf_counter() - t0
    ours = simulate(short, bench).truth
    err = max(float(np.max(np.abs(ours[k] - v)) / np.max(np.abs(v))) for k, v in ref.items())
    print(
        f"baseline solve_ivp(BDF, rtol 1e-6) on a {args.baseline_duration:g} s test: "
        f"{t_ref:.2f} s; ours {t_ours:.3f} s; ratio baseline/ours {t_ref / t_ours:.2f}; "
        f"largest difference {100 * err:.3f} % of channel range"
    )
    if args.baseline_duration != args.duration:
        print(
            f"extrapolated baseline for the {args.duration:g} s test: "
            f"{t_ref * (args.duration + 2) / (args.baseline_duration + 2):.0f} s"
        )


if __name__ == "__main__":
    main()
