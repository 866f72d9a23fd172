"""The fault signature table checked on the simulator (ideal profile).

For every class of :data:`workbench.diag.isolation.SIGNATURES` (L2 and L3 on one branch; a
positive bias of 10 sigma on each of its channels), simulates ``--seeds`` tests, runs the
diagnosers and the sensor checks calibrated on nominal tests, and reads the sign with which
each residual of the branch flagged over the ``--window`` seconds after the onset (+ / - from
the CUSUM's upper / lower sum, the sign held longest; 0: never flagged). Prints the table's
signs beside the observed ones and whether they match (a residual the table marks as moved
with either sign, ``*``, matches anything; ``p`` / ``m``, moved up / down or not at all, match
that sign or 0). Then an L1 (GH2 valve obstruction): the wall relation's sign on every branch
(expected silent: the chamber moves every wall alike) and the verdict held longest.

Usage: ``python benchmarks/signatures.py [--seeds 2] [--duration 30] [--rate 1000]``
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from sensor_faults import calibrated, noise_of, run_one, simulated

from workbench.diag.isolation import (  # noqa: E402
    ANY,
    LATE_DOWN,
    LATE_UP,
    MAYBE_DOWN,
    MAYBE_UP,
    PROMPT_DOWN,
    PROMPT_UP,
    SIGNATURES,
    SIGNED,
    flag_signs,
)
from workbench.record import Fault


def fault_of(kind: str, section: str, onset_s: float) -> Fault:
    if kind == "L2":
        return Fault("L2", section, onset_s, 0.01, 0.3)
    if kind == "L3":
        return Fault("L3", section, onset_s, 0.01, 0.3)
    ch = f"{section}.{kind}"
    return Fault("bias", section, onset_s, 0.01, 10.0 * noise_of(ch), channel=ch)


def _held_sign(tr: Any, onset_s: float, window_s: float) -> int:
    """The sign a residual flags with longest over the window after the onset (0: none)."""
    w = (tr.t >= onset_s) & (tr.t < onset_s + window_s)
    s = flag_signs(tr)[w]
    up, down = int(np.count_nonzero(s > 0)), int(np.count_nonzero(s < 0))
    return 0 if up == down == 0 else (1 if up >= down else -1)


def sign_text(v: int) -> str:
    marks = {1: "+", -1: "-", 0: "0", ANY: "*", MAYBE_UP: "p", MAYBE_DOWN: "m",
             LATE_UP: "u", LATE_DOWN: "d", PROMPT_UP: "U", PROMPT_DOWN: "D"}  # fmt: skip
    return marks[v]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--onset", type=float, default=12.0)
    ap.add_argument("--window", type=float, default=10.0)
    ap.add_argument("--section", default="V2")
    a = ap.parse_args()
    t0 = time.perf_counter()
    settings, sensor = calibrated(2, a.duration, a.rate)
    print(f"ideal profile, {a.rate:g} Hz, {a.duration:g} s tests, branch {a.section}, "
          f"{a.seeds} seed(s); residual order: {', '.join(SIGNED)}")  # fmt: skip
    print()
    print("| fault | table | observed (per seed) | match |")
    print("| --- | --- | --- | --- |")
    n_match = n_rows = 0
    for kind, table in SIGNATURES.items():
        fault = fault_of(kind, a.section, a.onset)
        expected = [table.get(r, 0) for r in SIGNED]
        seen, ok = [], True
        for seed in range(a.seeds):
            rec = simulated("S", 300 + seed, (fault,), a.duration, a.rate)
            traces, _ = run_one(rec, settings, sensor)
            by_key = {tr.key: tr for tr in traces}
            row = []
            for rel in SIGNED:
                tr = by_key.get(f"{rel}/{a.section}")
                if tr is None:
                    row.append(0)
                    continue
                row.append(_held_sign(tr, a.onset, a.window))
            seen.append("".join(sign_text(v) for v in row))
            ok = ok and all(e == ANY or e == o or (abs(e) == MAYBE_UP and o in (0, e // 3))
                                  or (abs(e) == LATE_UP and o in (0, e // 4))
                                  or (abs(e) == PROMPT_UP and o == e // 5)
                            for e, o in zip(expected, row, strict=True))  # fmt: skip
        n_rows += 1
        n_match += ok
        print(f"| {kind} | {''.join(sign_text(v) for v in expected)} | {' '.join(seen)} | "
              f"{'yes' if ok else 'NO'} |", flush=True)  # fmt: skip
    # L1 moves every wall by the same factor: the wall relation of every branch stays silent
    seen = []
    for seed in range(a.seeds):
        rec = simulated("S", 300 + seed, (Fault("L1", "GH2", a.onset, 0.01, 0.3),), a.duration,
                        a.rate)  # fmt: skip
        traces, verdict = run_one(rec, settings, sensor)
        walls = "".join(sign_text(_held_sign(tr, a.onset, a.window)) for tr in traces
                        if tr.diagnoser == "wall")  # fmt: skip
        main = verdict.main(a.onset, float("inf"))
        seen.append(f"{walls} ({main.text if main else 'no verdict'})")
    print()
    print(f"L1 (GH2 valve obstruction), wall residual of each branch: {'; '.join(seen)}")
    print()
    print(f"{n_match}/{n_rows} signatures match on every seed; wall time "
          f"{time.perf_counter() - t0:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()
