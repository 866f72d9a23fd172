"""False alarms, false verdicts and detection under each acquisition artefact and profile.

For each profile (ideal, realistic, bench-like) and each artefact of issue 19 (and none), a
small campaign is simulated: ``--nominal`` nominal firings and three faulty ones (an L3 leak of
30 % on V2, quick; V2.T_out stuck; a 0.01 bar/s drift of V2.P2), every test at its own operating
point (Pc 25-36 bar, MR 4.0-4.8) and with the artefact. Each nominal firing is analysed with
settings calibrated on the other nominal firings (leave-one-out: the diagnosers by
``workbench.diag.calibrate``, the sensor checks by ``calibrate_sensors``, as ``workbench
calibrate`` does), the faulty ones with settings calibrated on all of them; the analysis is the
pipeline every command runs, scored as ``workbench check`` scores it.

    python3 benchmarks/artefacts.py                       # 5 nominal, 30 s at 200 Hz, 2 workers
    python3 benchmarks/artefacts.py --profile bench-like --artefact spikes --artefact none

Printed, per profile and artefact: alarm events per nominal firing of each diagnoser, of the
redlines and of all sensor checks together (the units above 0 named), the nominal firings
with a verdict (false verdicts), and over the faulty firings the share detected on their place
and the share whose verdict names the fault. A calibration or an analysis that raised is
counted and named (``errors``). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from workbench.record import Fault  # noqa: E402
from workbench.sim.artefacts import ISSUE_19  # noqa: E402

PROFILES = ("ideal", "realistic", "bench-like")
DIAGNOSERS = ("PI", "KF-P", "KF-T", "DP")


@dataclass(frozen=True)
class Cell:
    profile: str
    artefact: str  # "none" or one artefact
    nominal: int
    duration_s: float
    rate_hz: float
    seed: int
    guard: str = "loo"  # the calibration guard: "loo", "in-sample" or "none"


@dataclass
class CellResult:
    cell: Cell
    fa_events: dict[str, float] = field(default_factory=dict)  # unit -> events per firing
    false_verdicts: int = 0
    dq_events: float = 0.0  # data-quality events (spikes, lost blocks) per nominal firing
    n_nominal: int = 0
    detected: int = 0
    isolated: int = 0
    n_faulty: int = 0
    errors: list[str] = field(default_factory=list)
    wall_s: float = 0.0


def faults(onset_s: float) -> tuple[Fault, ...]:
    """The three faulty firings' faults (test time)."""
    return (
        Fault("L3", "V2", onset_s, 0.01, 0.3),
        Fault("stuck", "V2", onset_s, 0.01, 0.0, channel="V2.T_out"),
        Fault("drift", "V2", onset_s, 0.01, 0.01e5, channel="V2.P2"),
    )


def _specs(cell: Cell) -> tuple[list[Any], list[Any]]:
    from workbench.sim import SimSpec
    from workbench.sim.profile import draw_operating_point

    arts = () if cell.artefact == "none" else (cell.artefact,)

    def spec(test_id: str, seed: int, fault: tuple[Fault, ...] = ()) -> SimSpec:
        return SimSpec(test_id=test_id, duration_s=cell.duration_s, rate_hz=cell.rate_hz,
                       seed=seed, operating_point=draw_operating_point(seed), faults=fault,
                       profile=cell.profile, artefacts=arts)  # fmt: skip

    nominal = [spec(f"N{k}", cell.seed + k) for k in range(cell.nominal)]
    onset = 0.5 * cell.duration_s
    faulty = [spec(f"F{k}", cell.seed + 100 + k, (f,)) for k, f in enumerate(faults(onset))]
    return nominal, faulty


def _settings(records: list[Any], guard: str) -> tuple[Any, Any]:
    """Settings as ``workbench calibrate`` writes them (``guard`` "loo"; "in-sample": the
    guard without its leave-one-out calibrations; "none": before the guard)."""
    from workbench.diag.calibrate import calibrate_guarded
    from workbench.diag.sensor import sensor_settings_of
    from workbench.sim import default_bench
    from workbench.sim.campaign import reference_tables

    ref = reference_tables(default_bench())
    if guard == "none":
        from workbench import diag
        from workbench.diag.sensor import calibrate_sensors

        settings = diag.calibrate(records, reference=ref)
        settings = settings.with_sensor(calibrate_sensors(records, settings))
    else:
        settings = calibrate_guarded(records, loo=guard == "loo", reference=ref).settings
    return settings, sensor_settings_of(None, settings)


def run_cell(cell: Cell) -> CellResult:
    from workbench.diag.pipeline import Pipeline
    from workbench.evaluate.check import score_analysis
    from workbench.sim import simulate

    start = time.perf_counter()
    out = CellResult(cell)
    nominal_specs, faulty_specs = _specs(cell)
    nominal = [simulate(s).record for s in nominal_specs]
    faulty = [simulate(s).record for s in faulty_specs]
    events: dict[str, float] = defaultdict(float)

    cache: dict[tuple[str, ...], tuple[Any, Any]] = {}

    def analyse(record: Any, calibration: list[Any]) -> Any:
        ids = tuple(r.meta.test_id for r in calibration)
        if ids not in cache:  # the faulty firings share the calibration on every nominal one
            cache[ids] = _settings(calibration, cell.guard)
        settings, sensor = cache[ids]
        analysis = Pipeline(settings, sensor, workers=1).analyse(record)
        return analysis, score_analysis(analysis)

    for k, rec in enumerate(nominal):
        try:
            analysis, run = analyse(rec, nominal[:k] + nominal[k + 1 :])
        except Exception as e:  # noqa: BLE001 - a measurement: count and name it
            out.errors.append(f"{rec.meta.test_id}: {type(e).__name__}: {e}"[:160])
            continue
        out.n_nominal += 1
        out.dq_events += analysis.quality.n_events
        for a in run.alarms:
            events[a.key.split("/", 1)[0]] += a.events
        if analysis.verdict is not None and analysis.verdict.spans:
            out.false_verdicts += 1
    for rec in faulty:
        try:
            _, run = analyse(rec, nominal)
        except Exception as e:  # noqa: BLE001
            out.errors.append(f"{rec.meta.test_id}: {type(e).__name__}: {e}"[:160])
            continue
        out.n_faulty += 1
        out.detected += sum(f.detected for f in run.faults)
        out.isolated += sum(f.detected and f.isolated for f in run.faults)
    n = max(out.n_nominal, 1)
    out.fa_events = {k: v / n for k, v in events.items()}
    out.dq_events /= n
    out.wall_s = time.perf_counter() - start
    return out


def _safe(cell: Cell) -> CellResult:
    try:
        return run_cell(cell)
    except Exception as e:  # noqa: BLE001
        r = CellResult(cell)
        r.errors.append(f"cell: {type(e).__name__}: {e}; {traceback.format_exc(limit=1)}"[:200])
        return r


def pooled(results: list[CellResult]) -> list[CellResult]:
    """One result per (profile, artefact): the campaigns of every seed pooled (rates per
    nominal firing over all of them, counts summed), in the order first met."""
    rows: dict[tuple[str, str], CellResult] = {}
    for r in results:
        key = (r.cell.profile, r.cell.artefact)
        if key not in rows:
            rows[key] = CellResult(r.cell)
        p = rows[key]
        for unit, v in r.fa_events.items():
            p.fa_events[unit] = p.fa_events.get(unit, 0.0) + v * r.n_nominal
        p.dq_events += r.dq_events * r.n_nominal
        p.false_verdicts += r.false_verdicts
        p.n_nominal += r.n_nominal
        p.detected += r.detected
        p.isolated += r.isolated
        p.n_faulty += r.n_faulty
        p.errors += r.errors
        p.wall_s += r.wall_s
    for p in rows.values():
        n = max(p.n_nominal, 1)
        p.fa_events = {k: v / n for k, v in p.fa_events.items()}
        p.dq_events /= n
    return list(rows.values())


def table(results: list[CellResult]) -> str:
    head = ["profile", "artefact", *DIAGNOSERS, "redline", "sensor checks", "units > 0",
            "false verdicts", "detected", "right verdict", "data quality", "errors"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in results:
        fa = r.fa_events
        sensor = sum(v for k, v in fa.items() if k not in (*DIAGNOSERS, "redline"))
        units = ", ".join(f"{k} {v:.1f}" for k, v in sorted(fa.items(), key=lambda kv: -kv[1])
                          if v > 0)  # fmt: skip
        nf = max(r.n_faulty, 1)
        cells = [r.cell.profile, r.cell.artefact,
                 *(f"{fa.get(d, 0.0):.2f}" for d in DIAGNOSERS), f"{fa.get('redline', 0.0):.2f}",
                 f"{sensor:.2f}", units or "-", f"{r.false_verdicts}/{r.n_nominal}",
                 f"{r.detected}/{r.n_faulty}" if r.n_faulty else "-",
                 f"{r.isolated / nf:.0%}" if r.n_faulty else "-", f"{r.dq_events:.1f}",
                 "; ".join(r.errors)[:120] or "-"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", action="append", choices=PROFILES, help="(repeatable)")
    ap.add_argument("--artefact", action="append", help="none or an artefact (repeatable)")
    ap.add_argument("--nominal", type=int, default=5, help="nominal firings (>= 2)")
    ap.add_argument("--duration", type=float, default=30.0, help="test time [s]")
    ap.add_argument("--rate", type=float, default=200.0, help="sample rate [Hz]")
    ap.add_argument("--seed", type=int, default=19, help="base seed")
    ap.add_argument("--seeds", type=int, default=1,
                    help="campaigns per cell (seeds SEED, SEED + 1000, ...), pooled")  # fmt: skip
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--guard",
        choices=("loo", "in-sample", "none"),
        default="loo",
        help="the calibration guard: as workbench calibrate (loo), without its "
        "leave-one-out calibrations, or none (before issue 19's guard)",
    )
    a = ap.parse_args(argv)
    profiles = a.profile or list(PROFILES)
    arts = a.artefact or ["none", *ISSUE_19]
    cells = [Cell(p, art, a.nominal, a.duration, a.rate, a.seed + 1000 * k, a.guard)
             for p in profiles for art in arts for k in range(a.seeds)]  # fmt: skip
    start = time.perf_counter()
    print(f"# {len(cells)} cells: {a.nominal} nominal + 3 faulty firings of {a.duration:g} s "
          f"at {a.rate:g} Hz each, seed {a.seed} ({a.seeds} seed(s) pooled per row), "
          f"guard {a.guard}, {a.workers} workers",
          flush=True)  # fmt: skip
    if a.workers > 1:
        with ProcessPoolExecutor(a.workers) as pool:
            results = list(pool.map(_safe, cells))
    else:
        results = [_safe(c) for c in cells]
    print(table(pooled(results)))
    print(f"# FA: alarm events per nominal firing (leave-one-out); wall time "
          f"{time.perf_counter() - start:.0f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
