"""Dropouts and gaps: the intervals where a channel the test carries has no sample (NaN).

The flag of a channel is raised while its samples are missing, at any time; the intervals,
with their durations, are :func:`gaps` of the trace (a lane in the replay). A dropout never
raises or clears a component flag: the diagnosers skip a missing sample (``Status.MISSING``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numba import njit

from workbench.diag.base import Trace
from workbench.diag.sensor import base as b
from workbench.diag.sensor.channel import ChannelCheck
from workbench.record import TestRecord

__all__ = ["DropoutCheck", "gaps"]


@njit(cache=True, nogil=True)
def dropout_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    n_missing = 0.0
    for j in range(x.shape[0]):
        lost = prm[j] > 0.5 and np.isnan(x[j])
        out[b.OUT_CH0 + j] = 1.0 if lost else 0.0
        n_missing += 1.0 if lost else 0.0
    out[b.OUT_RES] = n_missing
    out[b.OUT_NORM] = np.nan
    out[b.OUT_S1] = 0.0
    out[b.OUT_S2] = 0.0
    out[b.OUT_MU0] = 0.0
    out[b.OUT_FLAG] = 1.0 if n_missing > 0 else 0.0
    out[b.OUT_STATUS] = b.MISSING if n_missing > 0 else b.OK


@njit(cache=True, nogil=True)
def dropout_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        dropout_step(state, prm, t[i], buf, col)
        out[:, i] = col


def gaps(t: np.ndarray, lost: np.ndarray) -> list[tuple[float, float]]:
    """(start [s], duration [s]) of every run of lost samples; a run's duration reaches the
    next present sample (one lost sample at 100 Hz is a 10 ms gap)."""
    lost = np.asarray(lost, dtype=bool)
    if not lost.any():
        return []
    edges = np.diff(np.concatenate(([0], lost.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out = []
    for i0, i1 in zip(starts, stops, strict=True):
        end = float(t[i1]) if i1 < t.size else float(t[-1]) + dt
        out.append((float(t[i0]), end - float(t[i0])))
    return out


class DropoutCheck(ChannelCheck):
    name = "dropout"
    step_kernel = dropout_step
    run_kernel = dropout_run
    present: tuple[bool, ...] = ()

    def _setup(self) -> None:
        self.channels = self._channels()
        self._prm = np.ones(len(self.channels))
        self.n_state = 1

    def advance(self, block: TestRecord) -> np.ndarray:
        self._prm = np.array([1.0 if c in block else 0.0 for c in self.channels])
        return super().advance(block)

    def run(self, record: TestRecord) -> Trace:
        trace = super().run(record)
        return self.summarise(trace, record) if self.facts else trace

    def summarise(self, trace: Trace, record: TestRecord) -> Trace:
        """The gaps of each channel over the whole test: count, lost time, longest [s]."""
        info: dict[str, float | str] = {}
        for s in self.signals:
            g = gaps(trace.t, trace.extra[f"flag.{s}"])
            if g:
                info[f"gaps.{s}"] = float(len(g))
                info[f"gap_s.{s}"] = float(sum(d for _, d in g))
                info[f"longest_gap_s.{s}"] = float(max(d for _, d in g))
        return replace(trace, info=info)
