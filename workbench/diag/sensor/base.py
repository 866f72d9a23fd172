"""Shared machinery of the sensor checks: output layout, the streaming/batch wrapper, and the
learn-then-CUSUM tail of the analytical-redundancy residuals.

A check runs on one branch (``section``) and reads ``channels`` (its own branch's, or every
branch's for the cross-branch relations). Like the diagnosers (:mod:`workbench.diag.engine`),
each check has one compiled ``step`` (one sample in, the state updated in place, one output
column written) and one compiled ``run`` loop calling the same step, so :meth:`update` and
:meth:`run` give identical numbers.

Output rows (``OUT_*``): residual, normalised residual, S1, S2, flag, status, mu0; the channel
checks add one flag row per channel (``OUT_CH0 + j``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np
from numba import njit

from workbench.diag.base import Status, Step, Trace
from workbench.diag.cusum import cusum_update
from workbench.diag.settings import General
from workbench.record import TestRecord

__all__ = ["SensorCheck", "relation_tail", "N_OUT", "OUT_CH0"]

OUT_RES, OUT_NORM, OUT_S1, OUT_S2, OUT_FLAG, OUT_STATUS, OUT_MU0 = range(7)
N_OUT = 7
OUT_CH0 = 7  # first per-channel flag row of the channel checks

OK, MISSING, NO_ROOT, WARMUP = 0.0, 1.0, 2.0, 3.0

# relation parameter vector: model constant, then the CUSUM block
R_CONST, R_SIGMA, R_DELTA, R_LAM, R_START, R_STOP, R_LEARN = range(7)
N_RELATION_P = 7
# relation state: CUSUM block (4), learning sum, learning count, mu0, last time
X_SUM, X_N, X_MU0, X_T = 4, 5, 6, 7
N_RELATION_X = 8

_STATUS = tuple(Status)


@njit(cache=True, nogil=True)
def relation_tail(
    state: np.ndarray, prm: np.ndarray, t_s: float, r: float, status: float, out: np.ndarray
) -> None:
    """Learn mu0 on ``[start, start + learn)``, then run the two-sided CUSUM (paper Eq. 12)
    on ``r - mu0``; a missing or unusable sample (``status`` not OK) holds sums and flag."""
    dt = 0.0 if np.isnan(state[X_T]) else t_s - state[X_T]
    state[X_T] = t_s
    out[OUT_RES] = r
    out[OUT_MU0] = state[X_MU0]
    armed = prm[R_START] <= t_s < prm[R_STOP]
    if not armed:
        for j in range(4):
            state[j] = 0.0
        out[OUT_NORM] = np.nan
        out[OUT_S1] = 0.0
        out[OUT_S2] = 0.0
        out[OUT_FLAG] = 0.0
        out[OUT_STATUS] = WARMUP
        return
    if status != OK:
        out[OUT_NORM] = np.nan
        out[OUT_S1] = state[0]
        out[OUT_S2] = state[1]
        out[OUT_FLAG] = state[3]
        out[OUT_STATUS] = status
        return
    if t_s < prm[R_START] + prm[R_LEARN]:
        # the firing's own settled reference: mean residual of its first armed seconds
        state[X_SUM] += r
        state[X_N] += 1.0
        state[X_MU0] = state[X_SUM] / state[X_N]
        out[OUT_MU0] = state[X_MU0]
        out[OUT_NORM] = (r - state[X_MU0]) / prm[R_SIGMA]
        out[OUT_S1] = 0.0
        out[OUT_S2] = 0.0
        out[OUT_FLAG] = 0.0
        out[OUT_STATUS] = WARMUP
        return
    flag = cusum_update(state, 0, r, state[X_MU0], prm[R_DELTA], prm[R_LAM], 0.0, dt)
    out[OUT_NORM] = (r - state[X_MU0]) / prm[R_SIGMA]
    out[OUT_S1] = state[0]
    out[OUT_S2] = state[1]
    out[OUT_FLAG] = 1.0 if flag else 0.0
    out[OUT_STATUS] = OK


def relation_init(state: np.ndarray) -> None:
    """Fresh relation state: sums at zero, mu0 unknown (0 until learnt)."""
    state[:] = 0.0
    state[X_T] = np.nan


class SensorCheck:
    """Base of every sensor check. Subclasses set the class attributes and build
    ``self.channels``, ``self._prm`` and the state size in :meth:`_setup`."""

    name: ClassVar[str]
    #: branch signals the check is about (the per-channel flag rows, in this order)
    signals: ClassVar[tuple[str, ...]] = ()
    estimate_name: ClassVar[str] = ""
    estimate_unit: ClassVar[str] = ""
    step_kernel: ClassVar[Callable[..., None]]
    run_kernel: ClassVar[Callable[..., None]]
    n_state: int = 1
    channels: tuple[str, ...] = ()
    _prm: np.ndarray

    def __init__(self, section: str, settings: Any, general: General | None = None) -> None:
        self.section = section
        self.settings = settings
        self.general = general if general is not None else General()
        self.threshold = 0.0
        self._setup()
        self._state = np.zeros(self.n_state)
        self._x = np.zeros(len(self.channels))
        self._out = np.zeros(self.n_out)
        self.reset()

    @property
    def n_out(self) -> int:
        return N_OUT + len(self.signals)

    def _setup(self) -> None:
        raise NotImplementedError

    def _init_state(self) -> None:
        self._state[:] = 0.0

    # --- protocol -------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget all learned state: the next update behaves as the first."""
        self._init_state()

    def update(self, t_s: float, sample: Mapping[str, float]) -> Step:
        """One sample (channel -> SI value; absent or NaN = missing) in, one step out."""
        for j, c in enumerate(self.channels):
            self._x[j] = float(sample.get(c, np.nan))
        type(self).step_kernel(self._state, self._prm, float(t_s), self._x, self._out)
        o = self._out
        return Step(np.nan, np.nan, float(o[OUT_RES]), float(o[OUT_NORM]), float(o[OUT_S1]),
                    float(o[OUT_S2]), self.threshold, bool(o[OUT_FLAG] > 0.5),
                    _STATUS[int(o[OUT_STATUS])])  # fmt: skip

    def available(self, record: TestRecord) -> bool:
        """True when ``record`` has the channels this check needs."""
        return all(c in record for c in self.channels)

    def run(self, record: TestRecord) -> Trace:
        """The whole test (from the current state; :meth:`reset` first for a fresh run)."""
        n = record.n_samples
        x = np.full((len(self.channels), n), np.nan)
        for j, c in enumerate(self.channels):
            if c in record:
                x[j] = record[c]
        out = np.empty((self.n_out, n))
        type(self).run_kernel(self._state, self._prm, record.t, x, out)
        return self._trace(record.t, out)

    def _info(self) -> dict[str, float | str]:
        return {}

    def _trace(self, t: np.ndarray, out: np.ndarray) -> Trace:
        extra = {f"flag.{s}": out[OUT_CH0 + j] > 0.5 for j, s in enumerate(self.signals)}
        extra["mu0"] = out[OUT_MU0]
        n = t.size
        return Trace(
            diagnoser=self.name,
            section=self.section,
            t=t,
            estimate=np.full(n, np.nan),
            variance=np.full(n, np.nan),
            residual=out[OUT_RES],
            normalised=out[OUT_NORM],
            s1=out[OUT_S1],
            s2=out[OUT_S2],
            threshold=self.threshold,
            flag=out[OUT_FLAG] > 0.5,
            status=out[OUT_STATUS].astype(np.int8),
            estimate_name=self.estimate_name,
            estimate_unit=self.estimate_unit,
            extra=extra,
            info=self._info(),
        )


@njit(cache=True, nogil=True)
def run_loop_columns(x: np.ndarray, i: int, buf: np.ndarray) -> None:
    """Copy column ``i`` of ``x`` into the contiguous ``buf``."""
    for j in range(x.shape[0]):
        buf[j] = x[j, i]
