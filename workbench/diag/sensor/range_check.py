"""Out-of-physical-range values: a reading no working sensor of the circuit can give
(:data:`~workbench.diag.sensor.settings.PHYSICAL_RANGE`: negative absolute pressures, a
flow above the pumps' capacity, water colder than ice or hotter than boiling at the bench's
pressure...). Flagged while outside, at any time (also outside the arming window); a missing
sample holds the flag."""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.diag.sensor import base as b
from workbench.diag.sensor.channel import ChannelCheck
from workbench.diag.sensor.settings import PHYSICAL_RANGE

__all__ = ["RangeCheck"]


@njit(cache=True, nogil=True)
def range_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    worst = 0.0
    any_flag, any_present = False, False
    for j in range(x.shape[0]):
        v, lo, hi = x[j], prm[2 * j], prm[2 * j + 1]
        if not np.isnan(v):
            any_present = True
            state[j] = 1.0 if (v < lo or v > hi) else 0.0
            # residual: distance outside the band, in units of the band's width
            worst = max(worst, max(lo - v, v - hi) / (hi - lo))
        out[b.OUT_CH0 + j] = state[j]
        any_flag = any_flag or state[j] > 0.5
    out[b.OUT_RES] = worst
    out[b.OUT_NORM] = np.nan
    out[b.OUT_S1] = 0.0
    out[b.OUT_S2] = 0.0
    out[b.OUT_MU0] = 0.0
    out[b.OUT_FLAG] = 1.0 if any_flag else 0.0
    out[b.OUT_STATUS] = b.OK if any_present else b.MISSING


@njit(cache=True, nogil=True)
def range_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        range_step(state, prm, t[i], buf, col)
        out[:, i] = col


class RangeCheck(ChannelCheck):
    name = "range"
    step_kernel = range_step
    run_kernel = range_run

    def _setup(self) -> None:
        self.channels = self._channels()
        prm: list[float] = []
        for s in self.signals:
            prm += list(PHYSICAL_RANGE[s])
        self._prm = np.array(prm, dtype=np.float64)
        self.n_state = len(self.channels)
