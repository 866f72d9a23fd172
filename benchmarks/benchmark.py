"""Wall time of the diagnostic benchmark and its speed-up from 1 to 2 Dask workers.

    python benchmarks/benchmark.py                  # full matrix, 10 seeds of 30 s tests
    python benchmarks/benchmark.py --seeds 2        # quicker look

Runs ``run_benchmark`` (calibration + 19 cells x seeds, every diagnoser under two settings and
the threshold trade-off) on a LocalCluster of 2 workers and prints the wall time and the CPU
time of the jobs; then, on a smaller matrix, 1 and 2 workers alternately (twice each, best of
each) for the speed-up; then the cost of one job's parts, serially. The goal:
the full matrix with 10 seeds of 30 s tests in under 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import time

import pandas as pd


def _parts_of_one_job(seeds: int) -> dict[str, float]:
    """Seconds per job spent simulating, diagnosing (one setting) and scoring, serially."""
    from workbench import diag
    from workbench.evaluate.jobs import score_traces, simulate_job
    from workbench.evaluate.scenarios import BenchConfig, Cell, Job

    cfg = BenchConfig()
    settings = diag.default_settings()
    jobs = [Job(Cell("L3", "slow", "mid"), s, cfg) for s in range(seeds)]
    simulate_job(jobs[0])  # load the compiled kernels before timing
    sim = dia = sco = 0.0
    for job in jobs:
        t0 = time.perf_counter()
        record = simulate_job(job)
        t1 = time.perf_counter()
        traces = diag.run_diagnosers(record, settings)
        t2 = time.perf_counter()
        score_traces(traces, record.t, job, cfg.windows, "x")
        t3 = time.perf_counter()
        sim, dia, sco = sim + t1 - t0, dia + t2 - t1, sco + t3 - t2
    n = len(jobs)
    return {"simulate": sim / n, "diagnose": dia / n, "score": sco / n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--speedup-seeds", type=int, default=3,
                    help="seeds per cell of the 1-vs-2-worker runs")  # fmt: skip
    ap.add_argument("--skip-one-worker", action="store_true",
                    help="only the 2-worker run (no speed-up figure)")  # fmt: skip
    args = ap.parse_args()

    from workbench.evaluate.run import run_benchmark

    print(f"cores available: {len(os.sched_getaffinity(0))}; load average "
          f"{os.getloadavg()[0]:.1f} (shared machine: figures are noisy)")  # fmt: skip
    t0 = time.perf_counter()
    two = run_benchmark(seeds=args.seeds, workers=2)
    wall2 = time.perf_counter() - t0
    n_tests = int(two.info["simulated tests"])
    print(f"full matrix, {args.seeds} seeds ({n_tests} tests of 30 s at 1 kHz + 3 calibration "
          f"runs), 2 workers: {wall2:.1f} s  (goal < 120 s: "
          f"{'met' if wall2 < 120 else 'NOT met'})")  # fmt: skip
    print(f"  CPU time in the scored jobs: {two.job_cpu_s:.1f} s = {two.job_cpu_s / 2:.1f} s of "
          f"wall time on 2 dedicated cores before calibration and cluster start; load average "
          f"now {os.getloadavg()[0]:.1f}")  # fmt: skip
    if not args.skip_one_worker:
        # 1 and 2 workers alternately, twice each, on a smaller matrix; the best of each
        # (the machine is shared: the minimum is the least disturbed run)
        walls: dict[int, list[float]] = {1: [], 2: []}
        frames = {}
        for workers in (1, 2, 1, 2):
            t0 = time.perf_counter()
            res = run_benchmark(seeds=args.speedup_seeds, workers=workers)
            walls[workers].append(time.perf_counter() - t0)
            frames[workers] = res.results
        best1, best2 = min(walls[1]), min(walls[2])
        print(
            f"{args.speedup_seeds} seeds per cell ({19 * args.speedup_seeds} tests), best of 2: "
            f"1 worker {best1:.1f} s, 2 workers {best2:.1f} s; speed-up 1 -> 2 workers: "
            f"{best1 / best2:.2f}x  (all runs: 1 worker {walls[1]}, 2 workers {walls[2]})"
        )
        pd.testing.assert_frame_equal(frames[1], frames[2])
        print("results identical between 1 and 2 workers: yes")
    parts = _parts_of_one_job(3)
    total = sum(parts.values())
    per_job_ms = (total + parts["diagnose"] + parts["score"]) * 1e3
    print(
        "one job, serial: "
        + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in parts.items())
        + f" (one setting; a benchmark job diagnoses twice: ~{per_job_ms:.0f} ms)"
    )


if __name__ == "__main__":
    main()
