"""Stuck or flat-lined sensor.

Two tests on the channel's **fresh** samples (a sample equal to the previous one is a held
sample, as a slower acquisition exports on a fast time base):

* hold: no fresh sample for longer than ``max(hold_min_s, hold_factor * longest hold seen on
  nominal data)`` seconds of present samples;
* variance collapse: the exponentially weighted mean ``m`` (``collapse_n`` increments) of the
  squared increments ``d = x_k - x_k-1`` between fresh samples, against ``2 sigma^2`` of white
  noise with the channel's calibrated ``sigma``: stuck when ``m < collapse_ratio 2 sigma^2``.
  On nominal noise ``m / (2 sigma^2)`` is about chi^2 with ``2 collapse_n`` degrees of freedom
  over its mean; its lower 5 % tail (ratio 0.05 at n = 200) has a probability below 1e-100.

Residual: the longest hold over the channels, in units of its limit; normalised: the smallest
``m / (2 sigma^2)``. A missing sample neither advances the hold nor changes the flag.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.diag.sensor import base as b
from workbench.diag.sensor.channel import ChannelCheck

__all__ = ["StuckCheck"]

# parameters: start, stop, collapse ratio, n, then per channel (2 sigma^2, hold limit)
_START, _STOP, _RATIO, _N = range(4)
_P0 = 4
# state per channel: last value, held [s], last present time, m, fresh count, flag
_LAST, _HELD, _TPREV, _M, _NF, _FLAG = range(6)
_NX = 6


@njit(cache=True, nogil=True)
def stuck_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    armed = prm[_START] <= t_s < prm[_STOP]
    worst_hold, worst_var, any_flag, any_present = 0.0, np.inf, False, False
    for j in range(x.shape[0]):
        k, v = _NX * j, x[j]
        var2, limit = prm[_P0 + 2 * j], prm[_P0 + 2 * j + 1]
        if not np.isnan(v):
            any_present = True
            if np.isnan(state[k + _TPREV]):
                state[k + _LAST] = v
                state[k + _M] = var2
            elif v == state[k + _LAST]:
                state[k + _HELD] += t_s - state[k + _TPREV]
            else:
                d = v - state[k + _LAST]
                # m <- m + (d^2 - m) / n  (EWMA of squared fresh increments)
                state[k + _M] += (d * d - state[k + _M]) / prm[_N]
                state[k + _NF] += 1.0
                state[k + _LAST] = v
                state[k + _HELD] = 0.0
            state[k + _TPREV] = t_s
            flag = state[k + _HELD] > limit
            if state[k + _NF] >= prm[_N] and state[k + _M] < prm[_RATIO] * var2:
                flag = True
            state[k + _FLAG] = 1.0 if (flag and armed) else 0.0
        elif not armed:
            state[k + _FLAG] = 0.0
        if not np.isnan(state[k + _TPREV]):
            worst_hold = max(worst_hold, state[k + _HELD] / limit)
            worst_var = min(worst_var, state[k + _M] / var2)
        out[b.OUT_CH0 + j] = state[k + _FLAG]
        any_flag = any_flag or state[k + _FLAG] > 0.5
    out[b.OUT_RES] = worst_hold
    out[b.OUT_NORM] = worst_var if worst_var < np.inf else np.nan
    out[b.OUT_S1] = 0.0
    out[b.OUT_S2] = 0.0
    out[b.OUT_MU0] = 0.0
    out[b.OUT_FLAG] = 1.0 if any_flag else 0.0
    out[b.OUT_STATUS] = (b.OK if any_present else b.MISSING) if armed else b.WARMUP


@njit(cache=True, nogil=True)
def stuck_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        stuck_step(state, prm, t[i], buf, col)
        out[:, i] = col


class StuckCheck(ChannelCheck):
    name = "stuck"
    estimate_unit = "1"
    step_kernel = stuck_step
    run_kernel = stuck_run

    def _setup(self) -> None:
        s, g = self.settings, self.general
        self.channels = self._channels()
        prm = [g.start_s, g.stop_s, s.general.collapse_ratio, s.general.collapse_n]
        for c in self.channels:
            sigma = s.sigma(c)
            prm += [2.0 * sigma * sigma if sigma > 0 else np.nan, s.hold_limit_s(c)]
        self._prm = np.array(prm, dtype=np.float64)
        self.n_state = _NX * len(self.channels)

    def _init_state(self) -> None:
        self._state[:] = 0.0
        self._state[_TPREV::_NX] = np.nan

    def _info(self) -> dict[str, float | str]:
        return {f"hold_limit_s.{s}": self.settings.hold_limit_s(c)
                for s, c in zip(self.signals, self.channels, strict=True)}  # fmt: skip
