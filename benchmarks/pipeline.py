"""Cost of the whole analysis pipeline (every diagnoser, sensor check and the isolation, all
five branches) on one 150 s x 1 kHz test, batch and streaming, and whether both agree.

    python benchmarks/pipeline.py [--blocks 10 20 50 100] [--repeat 3] [--seconds 30]

Simulates a nominal test (calibration) and a test with an L3 leak on V2 at +60 s, calibrates
the diagnosers and the sensor checks on the nominal one, then, in this process:

- batch: ``Pipeline.analyse`` of the faulty test (threads, then one thread);
- streaming: the same pipeline fed ``--seconds`` of the test in blocks of each size, as a live
  monitor feeds what has arrived; CPU time per 1 kHz sample for all five branches together,
  and the share of one core a live 1 kHz firing costs (goal: <= 40 us, <= 4 %);
- the baseline, in the same process: the per-sample ``update()`` of the four diagnosers on one
  branch (the contract's streaming step, no sensor checks, no isolation), times five;
- streaming equals batch: the whole test streamed in blocks of 20 samples against the batch
  analysis, every trace array and every verdict span.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _tests(duration_s: float = 148.0):  # type: ignore[no-untyped-def]
    from workbench.record import Fault
    from workbench.sim import SimSpec, simulate

    nominal = simulate(SimSpec("N01", duration_s=duration_s, seed=11)).record
    leak = Fault("L3", "V2", 60.0, 0.01, 0.3)
    faulty = simulate(SimSpec("F01", duration_s=duration_s, seed=12, faults=(leak,))).record
    return nominal, faulty


def _cpu(fn) -> float:  # type: ignore[no-untyped-def]
    t = time.process_time()
    fn()
    return time.process_time() - t


def _streamed(pipeline, rec, block: int, i0: int, n: int) -> float:  # type: ignore[no-untyped-def]
    stream = pipeline.stream(rec.channels, end_s=float(rec.t[-1]), meta=rec)
    # the state at i0 does not matter for the cost: start the stream there
    t, data = rec.t, rec.data

    def go() -> None:
        for i in range(i0, i0 + n, block):
            stream.push(t[i : i + block], data[:, i : i + block])

    return _cpu(go)


def _update_baseline(rec, settings, n: int) -> float:  # type: ignore[no-untyped-def]
    """CPU seconds of the four diagnosers' per-sample update() on every branch, n samples."""
    from workbench.channels import SECTIONS
    from workbench.diag.run import build

    i0 = int(np.searchsorted(rec.t, 5.0))
    samples = [dict(zip(rec.channels, rec.data[:, i].tolist(), strict=True))
               for i in range(i0, i0 + n)]  # fmt: skip
    times = rec.t[i0 : i0 + n].tolist()
    diags = [build(name, sec, settings) for name in settings.diagnosers for sec in SECTIONS]

    def go() -> None:
        for t_s, smp in zip(times, samples, strict=True):
            for d in diags:
                d.update(t_s, smp)

    return _cpu(go)


def _equal(a, b) -> bool:  # type: ignore[no-untyped-def]
    fields = ("estimate", "variance", "residual", "normalised", "s1", "s2", "flag", "status")
    for x, y in zip(a.traces, b.traces, strict=True):
        if x.key != y.key:
            return False
        for f in fields:
            if not np.array_equal(getattr(x, f), getattr(y, f), equal_nan=True):
                return False
        for k in x.extra:
            if not np.array_equal(x.extra[k], y.extra[k], equal_nan=True):
                return False
    return a.verdict.spans == b.verdict.spans and a.verdict.gaps == b.verdict.gaps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, nargs="+", default=[10, 20, 50, 100])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=30.0, help="streamed per block size [s]")
    args = ap.parse_args()

    from workbench.diag import calibrate
    from workbench.diag.pipeline import Pipeline
    from workbench.diag.sensor import calibrate_sensors

    nominal, faulty = _tests()
    settings = calibrate([nominal])
    pipeline = Pipeline(settings, calibrate_sensors([nominal], settings))
    print(f"test: {faulty.n_samples} samples x {len(faulty.channels)} channels "
          f"({faulty.duration_s:.0f} s at {faulty.sample_rate_hz:.0f} Hz)")  # fmt: skip
    batch = pipeline.analyse(faulty)  # loads the compiled kernels
    print(f"pipeline: {len(batch.diagnosers)} diagnoser traces, {len(batch.checks)} sensor-check "
          f"traces, {len(batch.verdict.spans) if batch.verdict else 0} verdict spans")  # fmt: skip

    wall = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        pipeline.analyse(faulty)
        wall.append(time.perf_counter() - t)
    one = Pipeline(pipeline.settings, pipeline.sensor, workers=1)
    one_s = min(_cpu(lambda: one.analyse(faulty)) for _ in range(args.repeat))
    print(f"batch, whole pipeline: {min(wall):.2f} s wall (threads); one thread {one_s:.2f} s CPU")

    rate = faulty.sample_rate_hz
    n = int(args.seconds * rate)
    i0 = int(np.searchsorted(faulty.t, 10.0))
    base_n = min(n, 5000)
    base_s = min(_update_baseline(faulty, settings, base_n) for _ in range(args.repeat))
    base_us = base_s / base_n * 1e6
    print(f"baseline, update() per sample, 4 diagnosers x 5 branches (no checks, no isolation): "
          f"{base_us:.1f} us per sample")  # fmt: skip
    for block in args.blocks:
        cpu = min(_streamed(pipeline, faulty, block, i0, n) for _ in range(args.repeat))
        us = cpu / n * 1e6
        share = us * rate / 1e4
        print(f"streaming, blocks of {block:4d} samples ({block / rate * 1e3:5.1f} ms): "
              f"{us:6.1f} us CPU per sample, all five branches = {share:5.1f} % of a core at "
              f"{rate:.0f} Hz; {base_us / us:4.1f} x the baseline  (goal <= 40 us)")  # fmt: skip

    stream = pipeline.stream(faulty.channels, end_s=float(faulty.t[-1]), meta=faulty)
    for i in range(0, faulty.n_samples, 20):
        stream.push(faulty.t[i : i + 20], faulty.data[:, i : i + 20])
    same = _equal(batch, stream.finish())
    print(f"streaming (blocks of 20) equals batch, every trace and verdict: {same}")


if __name__ == "__main__":
    main()
