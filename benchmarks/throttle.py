"""False alarms of PI, KF-P and KF-T on nominal firings with a throttle step, out of sample.

    python benchmarks/throttle.py                    # 3 calibration firings, 4 throttled
    python benchmarks/throttle.py --firings 6 --profile realistic-held

Simulates ``--calibration`` nominal firings of the realistic profile (each at its own drawn
operating point) and calibrates on them, then ``--firings`` other nominal firings, each with a
throttle step (Pc 28 -> 36 bar or 36 -> 28 bar, alternately, at mid-test over 1 s), and prints
per diagnoser the alarm events (rising edges of the flag) per firing, the firings with an
alarm, and the largest CUSUM sum as a share of its threshold; then the sensor relations' alarm
events per firing (calibrated on the same firings; each relation re-armed after the step).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    from workbench.diag import calibrate, run_diagnosers
    from workbench.diag.sensor import RELATION_CHECKS, calibrate_sensors, run_sensor_checks
    from workbench.record import OperatingPoint
    from workbench.sim import SimSpec, simulate
    from workbench.sim.profile import ThrottleStep, draw_operating_point

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibration", type=int, default=3)
    ap.add_argument("--firings", type=int, default=4)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--profile", default="realistic")
    a = ap.parse_args()
    t0 = time.perf_counter()

    def spec(i: int, seed: int, **kw: object) -> SimSpec:
        return SimSpec(
            test_id=f"T{i}",
            duration_s=a.duration,
            rate_hz=a.rate,
            seed=seed,
            profile=a.profile,
            **kw,  # type: ignore[arg-type]
        )

    cal = [
        simulate(spec(i, 5000 + i, operating_point=draw_operating_point(5000 + i))).record
        for i in range(a.calibration)
    ]
    settings = calibrate(cal)
    sensor = calibrate_sensors(cal, settings)
    names = ("PI", "KF-P", "KF-T")
    relation_events = {n: 0 for n in RELATION_CHECKS}
    events = {n: 0 for n in names}
    alarmed = {n: 0 for n in names}
    peak = {n: 0.0 for n in names}
    for i in range(a.firings):
        lo, hi = OperatingPoint(28.0, 4.5), OperatingPoint(36.0, 4.5)
        start, to = (lo, hi) if i % 2 == 0 else (hi, lo)
        throttle = ThrottleStep(a.duration / 2, to)
        rec = simulate(spec(i, 7000 + i, operating_point=start, throttle=throttle)).record
        for tr in run_diagnosers(rec, settings, diagnosers=names):
            f = tr.flag.astype(np.float64)
            n = int(np.count_nonzero(np.diff(f, prepend=0.0) == 1.0))
            events[tr.diagnoser] += n
            if n:
                alarmed[tr.diagnoser] += 1
            s = np.nanmax(np.maximum(tr.s1, tr.s2)) / tr.threshold
            peak[tr.diagnoser] = max(peak[tr.diagnoser], float(s))
        for tr in run_sensor_checks(rec, settings, sensor, checks=list(RELATION_CHECKS)):
            f = tr.flag.astype(np.float64)
            relation_events[tr.diagnoser] += int(np.count_nonzero(np.diff(f, prepend=0.0) == 1.0))
    print(f"profile {a.profile}: {a.firings} throttled firings, calibrated on {a.calibration}")
    print("diagnoser  events/firing  branch-firings alarmed  max S/threshold")
    for n in names:
        print(f"{n:9s}  {events[n] / a.firings:13.2f}  {alarmed[n]:22d}  {peak[n]:15.2f}")
    print("sensor relations (re-armed after the step), alarm events per firing: "
          + ", ".join(f"{n} {v / a.firings:.2f}" for n, v in relation_events.items()))  # fmt: skip
    print(f"wall time {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
