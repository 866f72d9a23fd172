"""Sensor faults and isolation on the simulator (profile ideal, realistic or realistic-held).

Calibrates the diagnosers and the sensor checks on ``--calibration`` simulated nominal tests,
then runs, on further seeds:

- every sensor-fault cell on one branch (``--section``): bias of 3 sigma of the channel's noise
  (quick), drift (0.01 bar/s on a pressure, 0.02 K/s on a temperature, 0.1 %/s of the nominal
  flow), stuck, and a dropout losing ``--dropout`` of the samples, on each of P1, P2, Q, T_in,
  T_out, T_wall; and the component failures L2, L3 (mid, quick; L3 low, slow) and L1 (mid, quick);
- ``--nominal`` nominal tests out of sample (seeds not used by the calibration); with
  ``--throttle T`` every other one has a throttle step at T s.

Off the ideal profile every test draws its operating point from its seed; ``realistic-held``
calibrates the diagnosers on the same nominal tests without the hold (their calibration refuses
held channels) and the sensor checks on the held ones.

Prints per cell the detections (on the faulted branch or channel, or named by the verdict,
:func:`workbench.evaluate.check.score_run`), the delays against the issue's goals (stuck 1 s,
drift 10 s, bias 2 s), the share correctly isolated (class and branch/channel; bias and drift
are one verdict class), the alarms elsewhere, the component flags raised in dropout runs, then
the isolation matrix (true class x verdict held longest after the onset) and the false-alarm
events per nominal firing of the sensor checks together.

Usage: ``python benchmarks/sensor_faults.py [--seeds 2] [--profile ideal] [--only none]``
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from workbench.diag import calibrate
from workbench.diag.isolation import COMPONENT_DIAGNOSERS, true_class, verdict_class
from workbench.diag.pipeline import Pipeline
from workbench.diag.sensor import SENSOR_CHECKS, calibrate_sensors
from workbench.evaluate.check import score_run
from workbench.evaluate.metrics import alarm_events
from workbench.record import Fault, TestRecord
from workbench.sim import SimSpec, simulate
from workbench.sim.profile import (
    IDEAL,
    PROFILES,
    REALISTIC,
    REALISTIC_HELD,
    ThrottleStep,
    draw_operating_point,
)

SIGNALS = ("P1", "P2", "Q", "T_in", "T_out", "T_wall")
#: sensor noise 1 sigma of the simulator's ideal profile [SI]
NOISE = {"P": 0.05e5, "T": 0.3, "Q": 0.005}  # Q: a share of the nominal flow
Q_NOM = {"M": 1.5, "V1": 1.2, "V2": 1.2, "V3": 1.2, "T": 2.0}
GOALS_S = {"stuck": 1.0, "drift": 10.0, "bias": 2.0}


def noise_of(channel: str) -> float:
    sec, sig = channel.split(".")
    if sig == "Q":
        return NOISE["Q"] * Q_NOM[sec]
    return NOISE[sig[0]]


def drift_of(channel: str) -> float:
    sec, sig = channel.split(".")
    if sig == "Q":
        return 0.001 * Q_NOM[sec]
    return 0.01e5 if sig.startswith("P") else 0.02


def sensor_fault(kind: str, channel: str, onset_s: float, dropout: float) -> Fault:
    size = {"bias": 3.0 * noise_of(channel), "drift": drift_of(channel), "stuck": 0.0,
            "dropout": dropout}[kind]  # fmt: skip
    return Fault(kind, channel.split(".")[0], onset_s, 0.01, size, channel=channel)


def cells(section: str, onset_s: float, dropout: float) -> list[tuple[str, Fault | None]]:
    """(cell name, fault) of every cell; the fault is None for a nominal test."""
    out: list[tuple[str, Fault | None]] = []
    for kind in ("bias", "drift", "stuck", "dropout"):
        for sig in SIGNALS:
            ch = f"{section}.{sig}"
            out.append((f"{kind} {ch}", sensor_fault(kind, ch, onset_s, dropout)))
    out += [
        (f"L2 {section} mid quick", Fault("L2", section, onset_s, 0.01, 0.3)),
        (f"L3 {section} mid quick", Fault("L3", section, onset_s, 0.01, 0.3)),
        (f"L3 {section} low slow", Fault("L3", section, onset_s, 2.0, 0.1)),
        ("L1 mid quick", Fault("L1", "GH2", onset_s, 0.01, 0.3)),
    ]
    return out


#: simulation profile of every run (``--profile``)
PROFILE = [IDEAL]


def simulated(test_id: str, seed: int, faults: Sequence[Fault], duration_s: float,
              rate_hz: float, throttle_s: float | None = None) -> TestRecord:  # fmt: skip
    """One simulated test; off the ideal profile the operating point is drawn from the seed
    and ``throttle_s`` adds a throttle step (to Pc + 6 bar, or - 6 bar above 30 bar)."""
    extra: dict[str, Any] = {"profile": PROFILE[0]}
    if PROFILE[0] != IDEAL:
        point = draw_operating_point(seed)
        extra["operating_point"] = point
        if throttle_s is not None:
            pc = point.pc_bar + (6.0 if point.pc_bar < 30.0 else -6.0)
            extra["throttle"] = ThrottleStep(throttle_s, type(point)(pc, point.mr), 1.0)
    spec = SimSpec(test_id=test_id, duration_s=duration_s, rate_hz=rate_hz, seed=seed,
                   faults=tuple(faults), **extra)  # fmt: skip
    return simulate(spec).record


def calibrated(n: int, duration_s: float, rate_hz: float) -> tuple[Any, Any]:
    """Diagnoser and sensor-check settings calibrated on ``n`` nominal tests."""
    recs = [simulated(f"C{i}", 9000 + i, (), duration_s, rate_hz) for i in range(n)]
    if PROFILE[0] == REALISTIC_HELD:
        # the diagnosers' calibration refuses held channels (zero noise estimate): calibrate
        # them on the same tests acquired without the hold; the sensor checks on the held ones
        PROFILE[0] = REALISTIC
        try:
            free = [simulated(f"C{i}", 9000 + i, (), duration_s, rate_hz) for i in range(n)]
        finally:
            PROFILE[0] = REALISTIC_HELD
        settings = calibrate(free)
        return settings, calibrate_sensors(recs, settings)
    settings = calibrate(recs)
    return settings, calibrate_sensors(recs, settings)


def run_one(record: TestRecord, settings: Any, sensor: Any) -> tuple[list, Any]:
    analysis = Pipeline(settings, sensor, workers=1).analyse(record)
    return analysis.traces, analysis.verdict


def sensor_false_alarms(traces: Sequence[Any], start_s: float, where: Counter | None = None) -> int:
    """Alarm events of the sensor checks together (dropout lanes excepted); ``where`` counts
    them per trace key."""
    n = 0
    for tr in traces:
        if tr.diagnoser in SENSOR_CHECKS and tr.diagnoser != "dropout":
            k = alarm_events(tr.flag, tr.t, (start_s, math.inf))
            n += k
            if where is not None and k:
                where[tr.key] += k
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--duration", type=float, default=30.0, help="test time after ignition [s]")
    ap.add_argument("--rate", type=float, default=1000.0, help="sample rate [Hz]")
    ap.add_argument("--onset", type=float, default=12.0, help="fault onset, test time [s]")
    ap.add_argument("--section", default="V2")
    ap.add_argument("--calibration", type=int, default=2, help="nominal tests to calibrate on")
    ap.add_argument("--nominal", type=int, default=4, help="nominal tests out of sample")
    ap.add_argument("--dropout", type=float, default=0.3, help="share of samples lost")
    ap.add_argument("--only", default="", help="run only cells whose name contains this")
    ap.add_argument("--profile", default=IDEAL, choices=PROFILES, help="simulation profile")
    ap.add_argument(
        "--throttle",
        type=float,
        default=None,
        help="every other nominal test has a throttle step at this test time [s]",
    )
    a = ap.parse_args()
    PROFILE[0] = a.profile
    t0 = time.perf_counter()
    settings, sensor = calibrated(a.calibration, a.duration, a.rate)
    print(f"{a.profile} profile, {a.rate:g} Hz, {a.duration:g} s tests, onset {a.onset:g} s, "
          f"{a.seeds} seed(s) per cell, calibrated on {a.calibration} nominal tests")  # fmt: skip
    print()
    print("| cell | detected | delay median / max [s] | goal [s] | isolated | alarms elsewhere |")
    print("| --- | --- | --- | --- | --- | --- |")
    matrix: dict[str, Counter] = {}
    iso_total: Counter[str] = Counter()
    for name, fault in cells(a.section, a.onset, a.dropout):
        if a.only and a.only not in name:
            continue
        assert fault is not None
        delays, isolated, elsewhere, comp_in_dropout = [], 0, 0, 0
        for seed in range(a.seeds):
            rec = simulated("F", 100 + seed, (fault,), a.duration, a.rate)
            traces, verdict = run_one(rec, settings, sensor)
            out = score_run(traces, verdict, (fault,), False)
            fo = out.faults[0]
            if fo.detected:
                delays.append(fo.delay_s)
            isolated += fo.isolated
            elsewhere += len(out.false)
            column = verdict_class(verdict, fault.onset_s, fault)
            matrix.setdefault(true_class(fault), Counter())[column] += 1
            if fault.kind == "dropout":
                comp_in_dropout += sum(bool(tr.flag.any()) for tr in traces
                                       if tr.diagnoser in COMPONENT_DIAGNOSERS)  # fmt: skip
            if fo.detected:
                iso_total[fault.kind] += 1
                iso_total[f"ok {fault.kind}"] += fo.isolated
        d = f"{np.median(delays):.3f} / {max(delays):.3f}" if delays else "-"
        goal = GOALS_S.get(fault.kind)
        extra = f" (component flags: {comp_in_dropout})" if fault.kind == "dropout" else ""
        print(f"| {name} | {len(delays)}/{a.seeds} | {d} | {goal if goal else '-'} | "
              f"{isolated}/{a.seeds} | {elsewhere}{extra} |", flush=True)  # fmt: skip
    print()
    cols = sorted({c for row in matrix.values() for c in row})
    print("Isolation matrix (rows: true class; columns: verdict held longest after the onset)")
    print()
    print("| true \\ verdict | " + " | ".join(cols) + " |")
    print("| --- |" + " --- |" * len(cols))
    for row, counts in matrix.items():
        print(f"| {row} | " + " | ".join(str(counts.get(c, 0) or "") for c in cols) + " |")
    print()
    n_det = sum(v for k, v in iso_total.items() if not k.startswith("ok "))
    n_ok = sum(v for k, v in iso_total.items() if k.startswith("ok "))
    if n_det:
        print(f"correct isolation: {n_ok}/{n_det} detected runs ({100 * n_ok / n_det:.1f} %)")
    fa, comp_fa, where = [], [], Counter()
    for i in range(a.nominal):
        step = a.throttle if i % 2 else None
        rec = simulated(f"N{i}", 5000 + i, (), a.duration, a.rate, step)
        traces, _ = run_one(rec, settings, sensor)
        fa.append(sensor_false_alarms(traces, settings.general.start_s, where))
        comp_fa.append(sum(alarm_events(tr.flag, tr.t, (settings.general.start_s, math.inf))
                           for tr in traces if tr.diagnoser in COMPONENT_DIAGNOSERS))  # fmt: skip
    if fa:
        print(f"sensor-check false-alarm events per nominal firing (out of sample, {a.nominal} "
              f"firings of {a.duration:g} s): {np.mean(fa):.3f} (per firing: {fa}); "
              f"component diagnosers: {np.mean(comp_fa):.3f}")  # fmt: skip
        if where:
            print("sensor-check false alarms by check: "
                  + ", ".join(f"{k} {v}" for k, v in where.most_common()))  # fmt: skip
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
