"""Spikes: a single fresh sample far off both of its neighbours, which agree.

With ``lim = spike_k sqrt(2) sigma`` (``sigma`` the channel's calibrated noise), the fresh
sample ``x_k-1`` is a spike, confirmed one fresh sample later, when ``|x_k-1 - x_k-2| > lim``,
``|x_k-1 - x_k| > lim`` on the same side, and ``|x_k - x_k-2| < lim``: a step (a real change,
or a bias) is not a spike. On Gaussian noise a false spike needs two increments beyond
``spike_k = 8`` sigmas: about 1e-15 per sample. The flag lasts the confirming sample.

A spike is a **data-quality event** (electrical pick-up), not an anomaly of the firing: the
screening stage keeps it out of the models (:mod:`workbench.diag.screen`) and ``check``
reports it apart. A channel whose spikes keep coming is a sensor fault (a loose contact, a
failing transducer): :func:`spiking`, at least ``SPIKING_COUNT`` spikes within
``SPIKING_WINDOW_S``. Pick-up of one sample in 2000 at 1 kHz gives one spike per 2 s on
average: ten in 2 s has a Poisson probability of about 1e-7.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from workbench.diag.sensor import base as b
from workbench.diag.sensor.channel import ChannelCheck

__all__ = ["SpikeCheck", "spiking", "spiking_flag", "SPIKING_COUNT", "SPIKING_WINDOW_S"]

#: A channel with at least this many spikes within ``SPIKING_WINDOW_S`` [s] is spiking.
SPIKING_COUNT = 10
SPIKING_WINDOW_S = 2.0

_START, _STOP = range(2)
_P0 = 2  # then per channel: lim
_X1, _X2, _NSEEN = range(3)
_NX = 3


@njit(cache=True, nogil=True)
def spike_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    armed = prm[_START] <= t_s < prm[_STOP]
    n_spikes = 0.0
    any_present = False
    for j in range(x.shape[0]):
        k, v, lim = _NX * j, x[j], prm[_P0 + j]
        flag = False
        if not np.isnan(v):
            any_present = True
            if state[k + _NSEEN] == 0.0 or v != state[k + _X1]:
                if state[k + _NSEEN] >= 2.0:
                    a = state[k + _X1] - state[k + _X2]
                    c = state[k + _X1] - v
                    flag = abs(a) > lim and abs(c) > lim and a * c > 0.0
                    flag = flag and abs(v - state[k + _X2]) < lim and armed
                state[k + _X2] = state[k + _X1]
                state[k + _X1] = v
                state[k + _NSEEN] += 1.0
        out[b.OUT_CH0 + j] = 1.0 if flag else 0.0
        n_spikes += 1.0 if flag else 0.0
    out[b.OUT_RES] = n_spikes
    out[b.OUT_NORM] = np.nan
    out[b.OUT_S1] = 0.0
    out[b.OUT_S2] = 0.0
    out[b.OUT_MU0] = 0.0
    out[b.OUT_FLAG] = 1.0 if n_spikes > 0 else 0.0
    out[b.OUT_STATUS] = (b.OK if any_present else b.MISSING) if armed else b.WARMUP


@njit(cache=True, nogil=True)
def spike_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        spike_step(state, prm, t[i], buf, col)
        out[:, i] = col


class SpikeCheck(ChannelCheck):
    name = "spike"
    step_kernel = spike_step
    run_kernel = spike_run

    def _setup(self) -> None:
        s, g = self.settings, self.general
        self.channels = self._channels()
        k = s.general.spike_k
        lims = [k * math.sqrt(2.0) * s.sigma(c) for c in self.channels]
        self._prm = np.array([g.start_s, g.stop_s, *lims], dtype=np.float64)
        self.n_state = _NX * len(self.channels)


def spiking(flags: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per sample of one channel's spike flags (times ``t`` [s]): whether at least
    :data:`SPIKING_COUNT` spikes fell within the last :data:`SPIKING_WINDOW_S`, this one
    included (a spiking sensor: a sensor fault)."""
    flags = np.asarray(flags, bool)
    out = np.zeros(flags.size, bool)
    if np.count_nonzero(flags) < SPIKING_COUNT:
        return out
    count = np.cumsum(flags)
    first = np.searchsorted(t, t - SPIKING_WINDOW_S, side="right")
    before = np.where(first > 0, count[np.maximum(first - 1, 0)], 0)
    return np.asarray((count - before) >= SPIKING_COUNT, dtype=bool)


def spiking_flag(trace: Any) -> np.ndarray:
    """A spike check's branch flag as an alarm: any of its channels spiking (:func:`spiking`)."""
    out = np.zeros(trace.t.size, bool)
    for key, flags in trace.extra.items():
        if key.startswith("flag."):
            out |= spiking(flags, trace.t)
    return out
