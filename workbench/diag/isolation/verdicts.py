"""What the isolation says: a verdict, the spans of time over which a set of verdicts holds,
a test's verdict, and how the benchmark and ``check`` read them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "Verdict",
    "VerdictSpan",
    "TestVerdict",
    "median_step",
    "true_class",
    "verdict_class",
]

_NAMES = {"L2": "L2 outlet obstruction", "L3": "L3 leak"}


@dataclass(frozen=True)
class Verdict:
    """One isolated fault: ``kind`` (``L1``, ``L2``, ``L3``, ``bias/drift``, ``stuck``,
    ``out of range``, ``unexplained``, ``common mode``, or ``pending``: evidence not yet
    settled), ``where`` (branch, channel, ``GH2``, ``all branches``, or the flags left
    unexplained), its ``sign`` (bias/drift) and the flags that ``support`` it. ``rivals``:
    the classes that fit the evidence as well (a pending verdict's candidates; a verdict
    with rivals is never named). ``context``: what else explains the branch (a stuck
    channel)."""

    kind: str
    where: str
    sign: int = 0
    support: tuple[str, ...] = ()
    rivals: tuple[str, ...] = ()
    context: tuple[str, ...] = ()

    @property
    def named(self) -> bool:
        """True when the verdict names something (not ``pending``)."""
        return self.kind != "pending"

    @property
    def slot(self) -> str:
        """What the verdict is about, for settling: a branch for a branch's verdicts, the
        combustion side for L1 and common mode, the channel for stuck and out of range."""
        if self.kind in ("stuck", "out of range"):
            return self.where
        if self.kind in ("L1", "common mode"):
            return "common"
        if self.kind == "bias/drift":
            return self.where.split(".", 1)[0]
        if self.kind == "unexplained":
            return self.where.split("/", 1)[1].split(",")[0]
        return self.where

    @property
    def text(self) -> str:
        support = ", ".join(self.support)
        if self.kind in ("L2", "L3"):
            return f"{_NAMES[self.kind]}, {self.where} ({support} agree)"
        if self.kind == "L1":
            return f"L1 GH2 valve obstruction ({support})"
        if self.kind == "bias/drift":
            sign = "+" if self.sign > 0 else "-"
            return f"{self.where} bias/drift {sign} ({support})"
        if self.kind == "unexplained":
            return f"unexplained: {self.where} only"
        if self.kind == "common mode":
            return f"common mode: operating change ({support})"
        if self.kind == "pending":
            parts = [p for p in (support, " or ".join(self.rivals), ", ".join(self.context)) if p]
            return f"pending: {self.where} ({'; '.join(parts)})"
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

    def held(self, start_s: float, stop_s: float, pending: bool = False) -> dict[Verdict, float]:
        """Seconds each named verdict (and with ``pending`` the pending ones too) holds
        inside ``[start_s, stop_s)``."""
        out: dict[Verdict, float] = {}
        for s in self.spans:
            d = min(s.stop_s, stop_s) - max(s.start_s, start_s)
            if d > 0:
                for v in s.verdicts:
                    if pending or v.named:
                        out[v] = out.get(v, 0.0) + d
        return out

    def main(self, start_s: float, stop_s: float) -> Verdict | None:
        """The named verdict held longest inside the window (None: nothing named; a pending
        state is not a verdict, right or wrong)."""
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


def median_step(t: np.ndarray) -> float:
    """The median sample interval of a test [s] (0 for fewer than two samples)."""
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def true_class(fault: Any) -> str:
    """A fault as a row of the isolation matrix: ``L1``, ``L3 V2``, ``stuck V2.Q``,
    ``dropout V2.Q``, ``bias/drift V2.P2`` (bias and drift are one class of the verdict)."""
    if fault.kind == "L1":
        return "L1"
    if fault.kind in ("bias", "drift"):
        return f"bias/drift {fault.channel}"
    return f"{fault.kind} {fault.channel if fault.is_sensor_fault else fault.section}"


def verdict_class(verdict: TestVerdict, start_s: float, fault: Any = None) -> str:
    """The named verdict held longest from ``start_s`` as a column of the isolation matrix
    (same names as :func:`true_class`; ``pending`` when something was flagged but never
    named, ``none`` when nothing is flagged). A dropout is no verdict but the gaps of its
    channel: ``dropout <channel>`` when ``fault`` is a dropout with gaps."""
    if fault is not None and fault.kind == "dropout" and verdict.gaps.get(fault.channel):
        return f"dropout {fault.channel}"
    v = verdict.main(start_s, np.inf)
    if v is None:
        return "pending" if verdict.held(start_s, np.inf, pending=True) else "none"
    if v.kind == "L1":
        return "L1"
    return f"{v.kind} {v.where}"
