"""Wall time of the diagnostic benchmark and its speed-up from 1 to 2 Dask workers.

    python benchmarks/benchmark.py                  # full matrix, 10 seeds of 30 s tests
    python benchmarks/benchmark.py --seeds 2        # quicker look

Runs ``run_benchmark`` (calibration + 19 cells x seeds, every diagnoser under two settings and
the threshold trade-off) on a LocalCluster of 2 workers, then of 1 worker, in the same process,
and prints both wall times and the ratio; then the cost of one job's parts, serially. The goal
(issue 6): the full matrix with 10 seeds of 30 s tests in under 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import time

import pandas as pd


def _parts_of_one_job(seeds: int) -> dict[str, float]:
    """Seconds per job spent simulating, diagnosing (one setting) and scoring, serially."""
    from workbench import diag
    from workbench.bench.jobs import score_traces, simulate_job
    from workbench.bench.scenarios import BenchConfig, Cell, Job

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
    ap.add_argument("--skip-one-worker", action="store_true",
                    help="only the 2-worker run (no speed-up figure)")  # fmt: skip
    args = ap.parse_args()

    from workbench.bench.run import run_benchmark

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
        t0 = time.perf_counter()
        one = run_benchmark(seeds=args.seeds, workers=1)
        wall1 = time.perf_counter() - t0
        print(f"same run, 1 worker: {wall1:.1f} s")
        print(f"speed-up 1 -> 2 workers: {wall1 / wall2:.2f}x")
        pd.testing.assert_frame_equal(one.results, two.results)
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
