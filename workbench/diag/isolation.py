"""Fault isolation: from the flags of the diagnosers and sensor checks to a verdict per test
and time that names the fault class and the branch or channel.

The **signature table** (:data:`SIGNATURES`) gives, for every fault class, the sign with which
it moves each analytical-redundancy residual of its branch (``docs/diagnosers.md`` derives
each entry from the circuit model; ``benchmarks/signatures.py`` checks them on the simulator).
Sensor faults (bias and drift of a channel) may have either sign: the table gives the signs
of a positive one. Stuck, out-of-range and dropout are named directly by the channel checks.

Isolation, per sample (evaluated once per run of identical flags):

1. a channel flagged stuck or out of range is named ("V1.P2 stuck"); the residuals and the
   component diagnosers of its branch that read it are explained by it;
2. on each branch, the signs of the unexplained residuals are scored against every
   signature (a match +1, half of it for an adaptive residual that may go silent, an
   opposite or unexpected sign -2, an expected residual still silent -0.25; a component
   diagnoser that agrees with L2 or L3 +0.1): the best is named ("L3 leak, V2 (orifice+,
   outlet+, energy+, PI, KF-P agree)"); a tie goes to the class that
   moves the fewest residuals; a branch's verdict is kept while no residual contradicts it
   (a fault persists, and an adaptive residual such as KF-T's goes silent);
   KF-T's innovation is read with its sign as one more residual; a bias/drift verdict
   supported only by the cross-branch residuals (supply, inlet, wall, heating) of a branch,
   while another branch's sensor verdict names a channel they read or another branch has an
   L2 or L3 verdict, is that fault's echo and is dropped;
3. thermal flags (KF-T, redlines) without any hydraulic residual on two branches or more are
   the combustion side ("L1 GH2 valve obstruction (KF-T/M, KF-T/V2)"), checked first; a
   wall-probe verdict supported only by thermal residuals beside it is its echo and dropped
   (the wall relation reads the chamber off the other walls and should not move, but a
   transient of the chamber may still show in it);
   component flags left unexplained are named as such ("unexplained: KF-P/M only").

Dropouts are not flags: they are reported as gaps with their length.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.channels import BRANCH_SIGNALS, SECTIONS, branch_channel
from workbench.diag.base import Flags, Trace
from workbench.diag.registry import REGISTRY

__all__ = [
    "RELATIONS",
    "SIGNATURES",
    "COMPONENT_DIAGNOSERS",
    "THERMAL_DIAGNOSERS",
    "Verdict",
    "VerdictSpan",
    "TestVerdict",
    "isolate",
    "true_class",
    "verdict_class",
]

#: Analytical-redundancy residuals of a branch, in table order.
RELATIONS: tuple[str, ...] = (
    "orifice", "outlet", "supply", "energy", "inlet", "wall", "heating")  # fmt: skip
#: Residuals read with their sign by the isolation: the relations and KF-T's innovation.
SIGNED: tuple[str, ...] = (*RELATIONS, "KF-T")
#: Cross-branch residuals: a sensor fault on one branch also moves the other branches' ones.
CROSS_BRANCH: tuple[str, ...] = ("supply", "inlet", "wall", "heating")
#: A residual the fault class moves with either sign (neither scored for nor against).
ANY = 2
#: A residual the fault class may move with this sign, or leave silent (an adaptive one).
MAYBE_UP, MAYBE_DOWN = 3, -3

#: fault class -> sign of each residual it moves (positive fault; absent: not moved).
SIGNATURES: dict[str, dict[str, int]] = {
    # L2: the outlet law breaks; the 30 % lower flow also shows the few 0.1 % error of the
    # calibrated c in the orifice residual, KF-T re-identifies H (either sign); less water
    # through cavity 2 heats its wall
    "L2": {"outlet": -1, "energy": -1, "orifice": ANY, "KF-T": ANY, "wall": +1, "heating": +1},
    # L3: a large leak raises the flow enough to show the inlet line's small laminar term;
    # the water that leaks upstream of cavity 2 no longer cools its wall
    "L3": {
        "orifice": +1,
        "outlet": +1,
        "supply": MAYBE_UP,
        "energy": +1,
        "KF-T": +1,
        "wall": +1,
        "heating": +1,
    },
    "Q": {"orifice": +1, "outlet": +1, "supply": +1, "energy": +1, "KF-T": +1},
    "P1": {"orifice": -1, "supply": +1},
    "P2": {"orifice": +1, "outlet": -1},
    "T_in": {"energy": -1, "inlet": +1, "KF-T": -1, "wall": -1, "heating": -1},
    # KF-T's H absorbs a T_out drift, or a bias after a second: either sign or none
    "T_out": {"energy": +1, "KF-T": MAYBE_UP, "heating": +1},
    "T_wall": {"energy": -1, "KF-T": MAYBE_DOWN, "wall": +1},  # KF-T's H absorbs most of it
}
#: Component failures of a branch in the table; the other keys are branch signals.
BRANCH_FAULTS: tuple[str, ...] = ("L2", "L3")
_NAMES = {"L2": "L2 outlet obstruction", "L3": "L3 leak"}

#: Component diagnosers and the branch signals each reads.
COMPONENT_DIAGNOSERS: dict[str, tuple[str, ...]] = {
    name: cls.signals for name, cls in REGISTRY.items() if cls.sees
}
#: Component diagnosers that see each branch failure (a tie-breaker in the scoring).
_AGREE = {kind: tuple(n for n, c in REGISTRY.items() if kind in c.sees) for kind in ("L2", "L3")}
_RELATION_READS = {
    "orifice": ("Q", "P1", "P2"),
    "outlet": ("Q", "P2"),
    "supply": ("P1", "Q"),
    "energy": ("Q", "T_in", "T_out", "T_wall"),
    "inlet": ("T_in",),
    "wall": ("T_wall", "T_in"),
    "heating": ("T_out", "T_in"),
    "KF-T": COMPONENT_DIAGNOSERS["KF-T"],
}
_HYDRAULIC = ("orifice", "outlet", "supply")
#: Component diagnosers that see the combustion side (L1) through the wall temperatures.
THERMAL_DIAGNOSERS = tuple(n for n, c in REGISTRY.items() if "L1" in c.sees)


@dataclass(frozen=True)
class Verdict:
    """One isolated fault: ``kind`` (``L1``, ``L2``, ``L3``, ``bias/drift``, ``stuck``,
    ``out of range``, ``unexplained``), ``where`` (branch, channel, ``GH2``, or the flags left
    unexplained), its ``sign`` (bias/drift) and the flags that ``support`` it."""

    kind: str
    where: str
    sign: int = 0
    support: tuple[str, ...] = ()

    @property
    def text(self) -> str:
        if self.kind in ("L2", "L3"):
            return f"{_NAMES[self.kind]}, {self.where} ({', '.join(self.support)} agree)"
        if self.kind == "L1":
            return f"L1 GH2 valve obstruction ({', '.join(self.support)})"
        if self.kind == "bias/drift":
            sign = "+" if self.sign > 0 else "-"
            return f"{self.where} bias/drift {sign} ({', '.join(self.support)})"
        if self.kind == "unexplained":
            return f"unexplained: {self.where} only"
        return f"{self.where} {self.kind}"

    def names(self, kind: str, where: str) -> bool:
        """True when this verdict names fault ``kind`` at ``where`` (a branch for L2/L3, a
        channel for a sensor fault; bias and drift are one class of the verdict)."""
        if kind in ("bias", "drift"):
            return self.kind == "bias/drift" and self.where == where
        if kind == "L1":
            return self.kind == "L1"
        return self.kind == kind and self.where == where


@dataclass(frozen=True)
class VerdictSpan:
    """Verdicts holding over test time ``[start_s, stop_s)``."""

    start_s: float
    stop_s: float
    verdicts: tuple[Verdict, ...]

    @property
    def text(self) -> str:
        return "; ".join(v.text for v in self.verdicts)

    @property
    def key(self) -> tuple[tuple[str, str, int], ...]:
        """What the verdicts name (class, place, sign), without their support."""
        return tuple((v.kind, v.where, v.sign) for v in self.verdicts)


@dataclass
class TestVerdict:
    """A test's isolation: verdict spans (only where something is flagged), gaps per channel
    (start [s], duration [s]) and spikes per channel."""

    __test__ = False

    spans: list[VerdictSpan] = field(default_factory=list)
    gaps: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    spikes: dict[str, int] = field(default_factory=dict)

    def held(self, start_s: float, stop_s: float) -> dict[Verdict, float]:
        """Seconds each verdict holds inside ``[start_s, stop_s)``."""
        out: dict[Verdict, float] = {}
        for s in self.spans:
            d = min(s.stop_s, stop_s) - max(s.start_s, start_s)
            if d > 0:
                for v in s.verdicts:
                    out[v] = out.get(v, 0.0) + d
        return out

    def main(self, start_s: float, stop_s: float) -> Verdict | None:
        """The verdict held longest inside the window (None: nothing flagged)."""
        held = self.held(start_s, stop_s)
        return max(held, key=lambda v: held[v]) if held else None

    def merged(self, gap_s: float = 1.0) -> list[VerdictSpan]:
        """The spans with the same verdict texts merged across gaps shorter than ``gap_s``
        (a CUSUM hovering at its threshold) and across changes of the supporting flags."""
        out: list[VerdictSpan] = []
        longest: list[float] = []
        for s in self.spans:
            d = s.stop_s - s.start_s
            if out and out[-1].key == s.key and s.start_s - out[-1].stop_s < gap_s:
                # keep the support of the longest part
                verdicts = s.verdicts if d > longest[-1] else out[-1].verdicts
                longest[-1] = max(longest[-1], d)
                out[-1] = VerdictSpan(out[-1].start_s, s.stop_s, verdicts)
            else:
                out.append(s)
                longest.append(d)
        return out

    def first(self, start_s: float = -np.inf) -> VerdictSpan | None:
        return next((s for s in self.spans if s.stop_s > start_s), None)

    def lines(self, most: int = 8) -> list[str]:
        """Text lines printed by ``diagnose``: verdict spans (the first ``most``), gaps."""
        spans = self.merged()
        out = [f"{s.start_s:8.3f} - {s.stop_s:8.3f} s  {s.text}" for s in spans[:most]]
        if len(spans) > most:
            out.append(f"... and {len(spans) - most} more verdict changes")
        for ch, g in self.gaps.items():
            total = sum(d for _, d in g)
            longest = max(d for _, d in g)
            out.append(f"{ch} dropout: {len(g)} gap{'s' * (len(g) != 1)}, {total:.3f} s lost, "
                       f"longest {longest:.3f} s, first at {g[0][0]:.3f} s")  # fmt: skip
        for ch, n in self.spikes.items():
            out.append(f"{ch}: {n} spike{'s' * (n != 1)}")
        return out


def _score(kind: str, observed: Mapping[str, int], agree: int) -> tuple[float, int]:
    """(score, sign) of fault class ``kind`` against the observed residual signs."""
    sig = SIGNATURES[kind]
    best = (-np.inf, 0)
    for sign in (+1, -1) if kind not in BRANCH_FAULTS else (+1,):
        score = 0.0
        for rel, obs in observed.items():
            raw = sig.get(rel, 0)
            if raw == ANY:
                continue
            exp = sign * int(np.sign(raw))
            if abs(raw) == MAYBE_UP and obs in (0, exp):
                # an adaptive residual: silent is no evidence, moving with the sign half a match
                score += 0.5 * (obs != 0)
                continue
            if obs != 0 and obs == exp:
                score += 1.0
            elif obs != 0:
                score -= 2.0
            elif exp != 0:
                score -= 0.25
        if kind in BRANCH_FAULTS:
            score += 0.1 * agree
        best = max(best, (score, sign))
    return best


def _consistent(v: Verdict, observed: Mapping[str, int]) -> bool:
    """No observed residual sign contradicts verdict ``v``'s signature (silent ones do not)."""
    if v.kind in BRANCH_FAULTS:
        kind, sign = v.kind, 1
    elif v.kind == "bias/drift":
        kind, sign = v.where.split(".", 1)[1], v.sign
    else:
        return False
    sig = SIGNATURES[kind]
    return all(obs == 0 or sig.get(rel) == ANY or obs == sign * int(np.sign(sig.get(rel, 0)))
               for rel, obs in observed.items())  # fmt: skip


def _branch_verdicts(
    sec: str,
    column: Mapping[str, int],
    available: Sequence[str],
    previous: Mapping[str, Verdict] | None = None,
) -> tuple[list[Verdict], list[str]]:
    """Verdicts of one branch from one column of flags, and its unexplained component keys.
    ``previous``: the branch's verdict on the previous run of flags, kept while no residual
    contradicts it (a fault persists; an adaptive residual such as KF-T's going silent does
    not change the explanation)."""
    verdicts: list[Verdict] = []
    explained: set[str] = set()
    for sig in BRANCH_SIGNALS:
        ch = branch_channel(sec, sig)
        for kind in ("stuck", "range"):
            if column.get(f"{kind}/{ch}", 0):
                verdicts.append(Verdict("stuck" if kind == "stuck" else "out of range", ch))
                explained.add(sig)
    observed = {rel: column.get(f"{rel}/{sec}", 0) for rel in SIGNED
                if f"{rel}/{sec}" in available
                and not explained.intersection(_RELATION_READS[rel])}  # fmt: skip
    comp = [d for d in COMPONENT_DIAGNOSERS if column.get(f"{d}/{sec}", 0)
            and not explained.intersection(COMPONENT_DIAGNOSERS[d])]  # fmt: skip
    prev = (previous or {}).get(sec)
    if any(observed.values()) and prev is not None and _consistent(prev, observed):
        support = tuple(f"{r}{'+' if s > 0 else '-'}" for r, s in observed.items() if s)
        if prev.kind in BRANCH_FAULTS:
            support += tuple(d for d in _AGREE[prev.kind] if d in comp)
        verdicts.append(Verdict(prev.kind, prev.where, prev.sign, support))
        comp = []
    elif any(observed.values()):
        scores = {}
        for kind in SIGNATURES:
            agree = sum(d in comp for d in _AGREE.get(kind, ()))
            scores[kind] = _score(kind, observed, agree)
        # ties: the fault class that moves the fewest residuals (the simplest explanation),
        # then the first in the table (T_out before T_wall: the energy balance alone cannot
        # tell them apart, and it is six times more sensitive to T_out)
        kind = max(scores, key=lambda k: (scores[k][0], -len(SIGNATURES[k])))
        support = tuple(f"{r}{'+' if s > 0 else '-'}" for r, s in observed.items() if s)
        if kind in BRANCH_FAULTS:
            agreeing = tuple(d for d in _AGREE[kind] if d in comp)
            verdicts.append(Verdict(kind, sec, +1, support + agreeing))
        else:
            verdicts.append(Verdict("bias/drift", branch_channel(sec, kind), scores[kind][1],
                                    support))  # fmt: skip
        comp = []
    return verdicts, [f"{d}/{sec}" for d in comp]


def _thermal_only(sec: str, column: Mapping[str, int]) -> bool:
    """Branch ``sec`` has thermal flags and neither a hydraulic residual nor a channel flag."""
    if not any(column.get(f"{d}/{sec}", 0) for d in THERMAL_DIAGNOSERS):
        return False
    if any(column.get(f"{r}/{sec}", 0) for r in _HYDRAULIC):
        return False
    return not any(column.get(f"{k}/{branch_channel(sec, s)}", 0)
                   for k in ("stuck", "range") for s in BRANCH_SIGNALS)  # fmt: skip


def _cross_branch_echo(v: Verdict, others: Sequence[Verdict]) -> bool:
    """A bias/drift verdict supported only by cross-branch residuals, while another branch's
    sensor verdict names a signal those residuals read, or another branch has a leak or an
    obstruction (which changes its flow, pressures and temperatures): the echo of that fault."""
    if v.kind != "bias/drift" or not v.support:
        return False
    rels = {s[:-1] for s in v.support}
    if not rels <= set(CROSS_BRANCH):
        return False
    read = {sig for r in rels for sig in _RELATION_READS[r]}
    branch = v.where.split(".")[0]
    if any(o.kind in BRANCH_FAULTS and o.where != branch for o in others):
        return True
    return any(o is not v and o.kind in ("bias/drift", "stuck", "out of range")
               and o.where.split(".")[1] in read
               and o.where.split(".")[0] != branch
               and not {s[:-1] for s in o.support} <= set(CROSS_BRANCH)
               for o in others)  # fmt: skip


def _l1_echo(v: Verdict) -> bool:
    """A wall-probe bias/drift verdict supported only by thermal residuals (the wall relation,
    the energy balance, KF-T): what an L1 does to a wall when the chamber changes."""
    return (v.kind == "bias/drift" and v.where.endswith((".T_wall", ".T_out"))
            and {s[:-1] for s in v.support} <= {"wall", "heating", "energy", "KF-T"})  # fmt: skip


def _evaluate(
    column: Mapping[str, int],
    available: Sequence[str],
    previous: Mapping[str, Verdict] | None = None,
) -> tuple[Verdict, ...]:
    verdicts: list[Verdict] = []
    leftover: list[str] = []
    thermal = [sec for sec in SECTIONS if _thermal_only(sec, column)]
    if len(thermal) >= 2:
        # the combustion side heats every branch: thermal flags on two branches or more
        support = tuple(f"{d}/{sec}" for sec in thermal for d in THERMAL_DIAGNOSERS
                        if column.get(f"{d}/{sec}", 0))  # fmt: skip
        verdicts.append(Verdict("L1", "GH2", 0, support))
    for sec in SECTIONS:
        if len(thermal) >= 2 and sec in thermal:
            continue
        v, left = _branch_verdicts(sec, column, available, previous)
        verdicts += v
        leftover += left
    verdicts = [v for v in verdicts if not _cross_branch_echo(v, verdicts)]
    if len(thermal) >= 2:
        # the combustion side moves every wall: a wall-probe verdict beside L1 is its echo
        verdicts = [v for v in verdicts if not _l1_echo(v)]
    if leftover:
        verdicts.append(Verdict("unexplained", ", ".join(leftover)))
    return tuple(verdicts)


class Isolator:
    """Isolation of one test fed block by block (:meth:`push` the traces of consecutive
    blocks, then :meth:`finish`): the verdicts are evaluated once per run of identical flags,
    when the run starts, so a live monitor knows a verdict as soon as its flags are up. The
    whole test in one block is :func:`isolate`; any split into blocks gives the same
    :class:`TestVerdict`."""

    def __init__(self) -> None:
        self.verdict = TestVerdict()
        self._available: list[str] | None = None
        self._keys: list[str] = []
        self._dropout: list[str] = []  # channels of the dropout checks, in trace order
        self._spike_order: list[str] = []
        self._column: dict[str, int] | None = None  # the current run's flags (nonzero only)
        self._open: tuple[float, tuple[Verdict, ...]] | None = None  # span still running
        self._previous: dict[str, Verdict] = {}
        self._memo: dict[Any, tuple[Verdict, ...]] = {}
        self._gap_open: dict[str, float] = {}
        self._gaps: dict[str, list[tuple[float, float]]] = {}
        self._spikes: dict[str, int] = {}
        self._t_last = math.nan

    @property
    def current(self) -> tuple[Verdict, ...]:
        """The verdicts in force at the last sample pushed."""
        return self._open[1] if self._open is not None else ()

    def _start(self, units: Sequence[Flags]) -> None:
        self._available = [u.key for u in units]
        self._plan: list[tuple[int, int]] = []  # per unit: (how its rows are read, count)
        for u in units:
            name = u.diagnoser
            if name in SIGNED:
                self._plan.append((_SIGNED, 1))
                self._keys.append(u.key)
            elif name in COMPONENT_DIAGNOSERS:
                self._plan.append((_FLAG, 1))
                self._keys.append(u.key)
            elif name in ("stuck", "range") and u.signals:
                self._plan.append((_CHANNELS, len(u.signals)))
                self._keys += [f"{name}/{branch_channel(u.section, s)}" for s in u.signals]
            else:
                self._plan.append((_NONE, 0))
                if name == "dropout":
                    self._dropout += [branch_channel(u.section, s) for s in BRANCH_SIGNALS
                                      if s in u.signals]  # fmt: skip
                elif name == "spike":
                    self._spike_order += [branch_channel(u.section, s) for s in BRANCH_SIGNALS
                                          if s in u.signals]  # fmt: skip

    def _rows(self, units: Sequence[Flags], n: int) -> np.ndarray:
        """The block's flags, one int8 row per key: +1/-1 the sign of a signed residual's
        alarm, 1 a raised flag."""
        m = np.zeros((len(self._keys), n), np.int8)
        r = 0
        for u, (how, count) in zip(units, self._plan, strict=True):
            if how == _SIGNED:
                if u.flag.any():
                    up = u.s1 > u.threshold
                    m[r][u.flag & up] = 1
                    m[r][u.flag & ~up] = -1
            elif how == _FLAG:
                m[r] = u.flag
            elif how == _CHANNELS:
                assert u.channel is not None
                m[r : r + count] = u.channel
            r += count
        return m

    def _lost(self, units: Sequence[Flags], t: np.ndarray) -> None:
        """Dropout gaps (open ones carried to the next block) and spike counts."""
        for u in units:
            if u.channel is None or u.diagnoser not in ("dropout", "spike"):
                continue
            if u.diagnoser == "spike":
                if u.channel.any():
                    for s, k in zip(u.signals, np.count_nonzero(u.channel, axis=1), strict=True):
                        if k:
                            ch = branch_channel(u.section, s)
                            self._spikes[ch] = self._spikes.get(ch, 0) + int(k)
                continue
            for s, lost in zip(u.signals, u.channel, strict=True):
                ch = branch_channel(u.section, s)
                if lost.any() or ch in self._gap_open:
                    self._gap_runs(ch, t, lost)

    def _gap_runs(self, ch: str, t: np.ndarray, lost: np.ndarray) -> None:
        was = ch in self._gap_open
        edges = np.diff(np.concatenate(([int(was)], lost.astype(np.int8))))
        for i in np.flatnonzero(edges):
            if edges[i] > 0:
                self._gap_open[ch] = float(t[i])
            else:
                start = self._gap_open.pop(ch)
                self._gaps.setdefault(ch, []).append((start, float(t[i]) - start))

    def _close(self, stop_s: float) -> None:
        if self._open is not None:
            start, verdicts = self._open
            self.verdict.spans.append(VerdictSpan(start, stop_s, verdicts))
            self._open = None

    def push(self, traces: Sequence[Trace | Flags]) -> list[tuple[float, tuple[Verdict, ...]]]:
        """The traces of the next block (every diagnoser and check, the same keys each
        block); returns the verdict changes of the block: ``(time, verdicts in force)``."""
        changes: list[tuple[float, tuple[Verdict, ...]]] = []
        if not traces or traces[0].t.size == 0:
            return changes
        units = [u if isinstance(u, Flags) else Flags.of(u) for u in traces]
        if self._available is None:
            self._start(units)
        t = units[0].t
        self._lost(units, t)
        m = self._rows(units, t.size)
        if m.shape[0]:
            step = np.any(m[:, 1:] != m[:, :-1], axis=0)
            starts = np.concatenate(([0], np.flatnonzero(step) + 1))
            assert self._available is not None
            for i0 in starts:
                col = m[:, i0]
                column = {k: int(v) for k, v in zip(self._keys, col, strict=True) if v}
                if column == self._column:
                    continue  # the run goes on from the previous block
                self._column = column
                t0 = float(t[i0])
                if not column:
                    if self._open is not None:
                        self._close(t0)
                        changes.append((t0, ()))
                    continue
                # chattering CUSUMs repeat the same few columns: evaluate each (column,
                # verdicts kept so far) once
                memo_key = (tuple(column.items()), tuple(sorted(self._previous.items())))
                verdicts = self._memo.get(memo_key)
                if verdicts is None:
                    verdicts = _evaluate(column, self._available, self._previous)
                    self._memo[memo_key] = verdicts
                for v in verdicts:
                    if v.kind in ("L2", "L3"):
                        self._previous[v.where] = v
                    elif v.kind == "bias/drift":
                        self._previous[v.where.split(".")[0]] = v
                if self._open is not None and self._open[1] == verdicts:
                    continue
                self._close(t0)
                self._open = (t0, verdicts)
                changes.append((t0, verdicts))
        self._t_last = float(t[-1])
        return changes

    def finish(self, dt_s: float) -> TestVerdict:
        """The test's verdict: open spans and gaps end ``dt_s`` after the last sample."""
        end = self._t_last + dt_s
        self._close(end)
        for ch, start in self._gap_open.items():
            self._gaps.setdefault(ch, []).append((start, end - start))
        self._gap_open = {}
        self.verdict.gaps = {ch: self._gaps[ch] for ch in self._dropout if ch in self._gaps}
        self.verdict.spikes = {ch: self._spikes[ch] for ch in self._spike_order
                               if ch in self._spikes}  # fmt: skip
        return self.verdict


#: How the isolation reads a unit's flags (``Isolator._plan``).
_NONE, _SIGNED, _FLAG, _CHANNELS = range(4)


def median_step(t: np.ndarray) -> float:
    """The median sample interval of a test [s] (0 for fewer than two samples)."""
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def isolate(traces: Sequence[Trace]) -> TestVerdict:
    """The verdicts of one test from all its traces (diagnosers and sensor checks)."""
    iso = Isolator()
    iso.push(traces)
    return iso.finish(median_step(traces[0].t) if traces else 0.0)


def true_class(fault: Any) -> str:
    """A fault as a row of the isolation matrix: ``L1``, ``L3 V2``, ``stuck V2.Q``,
    ``dropout V2.Q``, ``bias/drift V2.P2`` (bias and drift are one class of the verdict)."""
    if fault.kind == "L1":
        return "L1"
    if fault.kind in ("bias", "drift"):
        return f"bias/drift {fault.channel}"
    return f"{fault.kind} {fault.channel if fault.is_sensor_fault else fault.section}"


def verdict_class(verdict: TestVerdict, start_s: float, fault: Any = None) -> str:
    """The verdict held longest from ``start_s`` as a column of the isolation matrix (same
    names as :func:`true_class`; ``none`` when nothing is flagged). A dropout is no verdict but
    the gaps of its channel: ``dropout <channel>`` when ``fault`` is a dropout with gaps."""
    if fault is not None and fault.kind == "dropout" and verdict.gaps.get(fault.channel):
        return f"dropout {fault.channel}"
    v = verdict.main(start_s, np.inf)
    if v is None:
        return "none"
    return "L1" if v.kind == "L1" else f"{v.kind} {v.where}"
