"""Base of the analytical-redundancy checks: a residual between channels that holds in the
nominal circuit, its mu0 learnt on the test's first armed seconds, and a CUSUM on it whose
threshold is designed for the bench-wide false-alarm target (see ``docs/diagnosers.md``).

A throttle step (the chamber pressure moving by more than ``throttle_step_pa`` within a second)
moves every steady-state relation while the walls re-settle: on a whole record (:meth:`run`)
each relation is disarmed from the step's start, waits ``settle_s`` after its end, and learns
a fresh mu0 at the new operating point. The streaming :meth:`update` does not see steps.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workbench.diag.sensor import base as b
from workbench.diag.sensor.settings import SensorSettings
from workbench.record import TestRecord

__all__ = ["RelationCheck", "throttle_steps", "PC_CHANNEL"]

PC_CHANNEL = "chamber.Pc"


class ThrottleDetector:
    """Causal detection of throttle steps, block by block: a step starts at the first sample
    where the chamber pressure's ``window_s`` moving mean [Pa] differs by more than
    ``step_pa`` from its value ``lag_s`` earlier, and ends at the last such sample of the run.
    Fed the whole record at once or in consecutive blocks, it reports the same events: it
    keeps just the history the next block's windows reach back to."""

    def __init__(self, step_pa: float, window_s: float = 0.5, lag_s: float = 1.0) -> None:
        self.step_pa, self.window_s, self.lag_s = float(step_pa), float(window_s), float(lag_s)
        self._t = np.empty(0)
        self._pc = np.empty(0)
        self._in_step = False
        self._last_s = math.nan  # time of the last sample of the current step
        self._block: TestRecord | None = None
        self._events: list[tuple[int, str, float]] = []

    def events(self, block: TestRecord) -> list[tuple[int, str, float]]:
        """:meth:`push` of the block's chamber pressure, once per block however many
        relations ask."""
        if block is not self._block:
            pc = block[PC_CHANNEL] if PC_CHANNEL in block else None
            self._block, self._events = block, self.push(block.t, pc)
        return self._events

    def push(self, t: np.ndarray, pc: np.ndarray | None) -> list[tuple[int, str, float]]:
        """Events of this block, in order: ``(index in the block, "start" | "end", time)``;
        an end is reported at the first sample after the step (its time is the step's last
        sample). ``pc`` None: no chamber pressure, no event."""
        if pc is None or t.size == 0:
            return []
        h = self._t.size
        tt = np.concatenate((self._t, t))
        pp = np.concatenate((self._pc, pc))
        ok = np.isfinite(pp)
        c = np.concatenate(([0.0], np.cumsum(np.where(ok, pp, 0.0))))
        n = np.concatenate(([0], np.cumsum(ok)))

        def mean(idx: np.ndarray) -> np.ndarray:
            """The ``window_s`` mean ending at each sample ``idx`` (NaN: none finite)."""
            lo = np.searchsorted(tt, tt[idx] - self.window_s, side="right")
            cnt = n[idx + 1] - n[lo]
            with np.errstate(invalid="ignore", divide="ignore"):
                return np.where(cnt > 0, (c[idx + 1] - c[lo]) / np.maximum(cnt, 1), np.nan)

        j = np.searchsorted(tt, tt[h:] - self.lag_s, side="right") - 1
        with np.errstate(invalid="ignore"):
            change = (j >= 0) & (
                np.abs(mean(np.arange(h, tt.size)) - mean(np.maximum(j, 0))) > self.step_pa
            )
        events: list[tuple[int, str, float]] = []
        edges = np.flatnonzero(np.diff(np.concatenate(([self._in_step], change)).astype(np.int8)))
        for i in edges:
            if change[i]:
                events.append((int(i), "start", float(t[i])))
            else:
                last = float(t[i - 1]) if i > 0 else self._last_s
                events.append((int(i), "end", last))
        self._in_step = bool(change[-1])
        if self._in_step:
            self._last_s = float(t[-1])
        # keep what the next samples' windows reach: from the window of the oldest sample a
        # later lag can land on
        oldest = int(np.searchsorted(tt, tt[-1] - self.lag_s, side="right")) - 1
        keep = 0
        if oldest >= 0:
            keep = int(np.searchsorted(tt, tt[oldest] - self.window_s, side="right"))
        self._t, self._pc = tt[keep:], pp[keep:]
        return events


def throttle_steps(
    t: np.ndarray, pc: np.ndarray, step_pa: float, window_s: float = 0.5, lag_s: float = 1.0
) -> list[tuple[float, float]]:
    """Throttle steps of a whole record: ``(start, end)`` test times [s] as
    :class:`ThrottleDetector` finds them (an unfinished step ends at the record's end)."""
    steps: list[tuple[float, float]] = []
    start = math.nan
    for _, kind, t_s in ThrottleDetector(step_pa, window_s, lag_s).push(t, pc):
        if kind == "start":
            start = t_s
        else:
            steps.append((start, t_s))
    if not math.isnan(start) and (not steps or steps[-1][0] != start):
        steps.append((start, float(t[-1])))
    return steps


class RelationCheck(b.SensorCheck):
    """A residual check; subclasses give ``inputs`` (channel names in the kernel's order)
    and ``extra_parameters`` (appended after the common block)."""

    #: signals whose sensor faults move this residual (for the signature table and isolation)
    involves: ClassVar[tuple[str, ...]] = ()
    has_cusum: ClassVar[bool] = True
    settings: SensorSettings

    def inputs(self) -> tuple[str, ...]:
        raise NotImplementedError

    def extra_parameters(self) -> list[float]:
        return []

    def _setup(self) -> None:
        rel = self.settings.relation(self.name, self.section)
        g, sg = self.general, self.settings.general
        self.relation_settings = rel
        self.channels = self.inputs()
        prm = [0.0] * b.N_RELATION_P
        prm[b.R_CONST], prm[b.R_SIGMA] = rel.constant, rel.sigma
        prm[b.R_DELTA], prm[b.R_LAM] = rel.delta, rel.lambda_
        prm[b.R_START], prm[b.R_STOP], prm[b.R_LEARN] = g.start_s, g.stop_s, sg.learn_s
        self._prm = np.array(prm + self.extra_parameters(), dtype=np.float64)
        self.threshold = float(rel.lambda_ * rel.delta)
        self.n_state = b.N_RELATION_X

    def _init_state(self) -> None:
        b.relation_init(self._state)

    def reset(self) -> None:
        """Forget all learned state, the throttle steps seen included."""
        super().reset()
        if not hasattr(self, "_start_s"):  # the first reset, at the end of construction
            self._start_s = float(self._prm[b.R_START])
            self._stop_s = float(self._prm[b.R_STOP])
        self._prm[b.R_START] = self._start_s
        self._detector = ThrottleDetector(self.settings.general.throttle_step_pa)
        self._step_ignored = False
        self._steps: list[str] = []
        self._step_start_s = math.nan

    def share(self, detector: ThrottleDetector) -> None:
        """Read the throttle steps off ``detector`` (one for every relation of a stream)."""
        self._detector = detector

    def advance(self, block: TestRecord) -> np.ndarray:
        """The next block from the current state, disarmed from each throttle step's start,
        re-armed ``settle_s`` after its end with a fresh mu0 (module docstring)."""
        t = block.t
        x = self.inputs_of(block)
        events = self._detector.events(block)
        if not events:
            out = np.empty((self.n_out, t.size))
            type(self).run_kernel(self._state, self._prm, t, x, out)
            return out
        out = np.empty((self.n_out, t.size))
        i = 0
        for at, kind, t_s in [*events, (t.size, "", math.nan)]:
            if at > i:  # the kernels take C-contiguous blocks
                seg = np.empty((self.n_out, at - i))
                type(self).run_kernel(self._state, self._prm, t[i:at],
                                      np.ascontiguousarray(x[:, i:at]), seg)  # fmt: skip
                out[:, i:at] = seg
                i = at
            if kind:
                self._on_step(kind, t_s)
        return out

    def _on_step(self, kind: str, t_s: float) -> None:
        """A throttle step starts (disarm, forget mu0) or ends (re-arm ``settle_s`` later); a
        step starting after the arming window, or over before it, changes nothing."""
        if kind == "start":
            self._step_ignored = t_s >= self._stop_s
            if self._step_ignored:
                return
            self._step_start_s = t_s
            self._init_state()  # a fresh state, as a new firing: mu0 is learnt again
            self._prm[b.R_START] = math.inf
            return
        if self._step_ignored:
            return
        if t_s <= self._start_s:
            self._prm[b.R_START] = self._start_s
            return
        self._prm[b.R_START] = max(self._start_s, t_s + self.settings.general.settle_s)
        self._steps.append(f"{self._step_start_s:.2f}-{t_s:.2f} s")

    def _info(self) -> dict[str, float | str]:
        r = self.relation_settings
        info: dict[str, float | str] = {
            "constant": r.constant, "sigma": r.sigma, "sigma_lr": r.sigma_lr,
            "wander": r.wander, "between": r.between, "delta": r.delta,
            "lambda": r.lambda_}  # fmt: skip
        if self._steps:
            info["throttle_steps"] = ", ".join(self._steps)
        return info
