"""Shared machinery of the sensor checks: their place on the diagnoser contract, output layout,
the streaming/batch wrapper, and the learn-then-CUSUM tail of the analytical-redundancy
residuals.

Every check is a :class:`~workbench.diag.base.Diagnoser` (settings type
:class:`~workbench.diag.sensor.settings.SensorSettings`; the registry is
:data:`workbench.diag.registry.SENSOR_REGISTRY`). A check runs on one branch (``section``) and
reads ``channels`` (its own branch's, or every branch's for the cross-branch relations). Like
the diagnosers (:mod:`workbench.diag.engine`), each check has one compiled ``step`` (one
sample in, the state updated in place, one output column written) and one compiled ``run``
loop calling the same step, so :meth:`update` and :meth:`run` give identical numbers.

Output rows (``OUT_*``): residual, normalised residual, S1, S2, flag, status, mu0; the channel
checks add one flag row per channel (``OUT_CH0 + j``).
"""

from __future__ import annotations

from collections.abc import Callable, Container, Mapping, Sequence
from typing import Any, ClassVar, cast

import numpy as np
from numba import njit

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.base import (
    Diagnoser,
    Flags,
    Status,
    Step,
    Trace,
    compact_flag,
    compact_rows,
    compact_status,
    constant_series,
)
from workbench.diag.cusum import cusum_update
from workbench.diag.kfp import KFP
from workbench.diag.kft import KFT
from workbench.diag.sensor.settings import SensorSettings
from workbench.diag.settings_base import General
from workbench.record import TestRecord

__all__ = ["SensorCheck", "relation_tail", "a_priori_noise", "N_OUT", "OUT_CH0"]

#: Where the a-priori noise 1 sigma of each branch signal is read: the diagnoser blocks'
#: defaults (``workbench.diag.sensor.calibrate.channel_noise`` reads the same keys off
#: calibrated settings).
_NOISE_FIELDS: dict[str, tuple[type[Diagnoser[Any]], str]] = {
    "P1": (KFP, "sigma_p1"), "P2": (KFP, "sigma_p2"), "Q": (KFP, "sigma_q"),
    "T_in": (KFT, "sigma_t_in"), "T_out": (KFT, "sigma_t_out"), "T_wall": (KFT, "sigma_t_wall"),
}  # fmt: skip


def a_priori_noise(rate_hz: float) -> dict[str, float]:
    """Channel -> a-priori noise 1 sigma [SI] of every branch channel: the KF-P and KF-T
    default blocks' sensor sigmas (the bench's nominal table)."""
    out = {}
    for sec in SECTIONS:
        for sig, (cls, key) in _NOISE_FIELDS.items():
            out[branch_channel(sec, sig)] = float(getattr(cls.default_settings(sec, rate_hz), key))
    return out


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


class SensorCheck(Diagnoser[SensorSettings]):
    """Base of every sensor check: a diagnoser of the contract. Subclasses set the class
    attributes and build ``self.channels``, ``self._prm`` and the state size in
    :meth:`_setup`.

    ``signals`` are the branch signals a check is about, one flag row each (the channel
    checks: every branch signal); the relations have none and read the ``channels`` their
    ``inputs()`` give (other branches' channels too, for the cross-branch ones). The
    analytical-redundancy residuals (:class:`~workbench.diag.sensor.relation.RelationCheck`)
    flag from a CUSUM (``has_cusum``); the channel checks do not.
    """

    name: ClassVar[str]
    #: branch signals the check is about (the per-channel flag rows, in this order)
    signals: ClassVar[tuple[str, ...]] = ()
    settings_type: ClassVar[type[Any]] = SensorSettings
    has_cusum: ClassVar[bool] = False
    estimate_name: ClassVar[str] = ""
    estimate_unit: ClassVar[str] = ""
    step_kernel: ClassVar[Callable[..., None]]
    run_kernel: ClassVar[Callable[..., None]]
    n_state: int = 1
    channels: tuple[str, ...] = ()
    _all_rows: np.ndarray | None = None  # the rows of every channel, when all are present
    _all_rows_of: tuple[str, ...] | None = None
    _prm: np.ndarray

    def __init__(
        self, section: str, settings: SensorSettings, general: General | None = None
    ) -> None:
        super().__init__(section, settings, general)
        self.threshold = 0.0
        self._setup()
        self._state = np.zeros(self.n_state)
        self._x = np.zeros(len(self.channels))
        self._out = np.zeros(self.n_out)
        self.reset()

    # --- the contract's class hooks -------------------------------------------------------
    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> SensorSettings:
        """A-priori settings: the bench's nominal channel noise (the KF-P and KF-T default
        sigmas), no hold seen, no relation block. The relation blocks (constants, residual
        sigmas and a CUSUM designed over every relation together) need the branch's
        diagnoser settings: ``default_sensor_settings(settings)`` or ``calibrate_sensors``
        of :mod:`workbench.diag.sensor.calibrate` give them; a relation without its block
        computes its residual but never flags (``RelationSettings()``)."""
        return SensorSettings(noise=a_priori_noise(rate_hz), source="defaults")

    @classmethod
    def lacking(cls, section: str, present: Container[str]) -> tuple[str, ...]:
        """The channels it reads on (and, cross-branch, around) ``section`` that are not
        ``present`` when it cannot run; ``()`` when it can (a channel check runs on any
        channel of its branch, a cross-branch relation on its own channels and two other
        branches')."""
        check = cls(section, cls.default_settings(section, 1000.0))
        # ``available`` asks only ``channel in record``
        if check.available(cast(TestRecord, present)):
            return ()
        return tuple(c for c in check.channels if c not in present)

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
        extra = {f"flag.{s}": float(o[OUT_CH0 + j] > 0.5) for j, s in enumerate(self.signals)}
        extra["mu0"] = float(o[OUT_MU0])
        return Step(np.nan, np.nan, float(o[OUT_RES]), float(o[OUT_NORM]), float(o[OUT_S1]),
                    float(o[OUT_S2]), self.threshold, bool(o[OUT_FLAG] > 0.5),
                    _STATUS[int(o[OUT_STATUS])], extra)  # fmt: skip

    def available(self, record: TestRecord) -> bool:
        """True when ``record`` has the channels this check needs."""
        return all(c in record for c in self.channels)

    def run(self, record: TestRecord) -> Trace:
        """The whole test (from the current state; :meth:`reset` first for a fresh run)."""
        return self._trace(record.t, self.advance(record))

    def inputs_of(self, block: TestRecord) -> np.ndarray:
        """The check's channels over ``block``, one row each in kernel order (NaN: absent)."""
        rows = self.rows_in(block)
        if self._all_rows_of is not block.channels:
            self._all_rows = np.array(rows, np.intp) if -1 not in rows else None
            self._all_rows_of = block.channels
        if self._all_rows is not None:
            return block.data.take(self._all_rows, axis=0)
        x = np.full((len(self.channels), block.n_samples), np.nan)
        for j, i in enumerate(rows):
            if i >= 0:
                x[j] = block.data[i]
        return x

    def advance(self, block: TestRecord) -> np.ndarray:
        """The kernel's output rows over the next block (``OUT_*``)."""
        out = np.empty((self.n_out, block.n_samples))
        type(self).run_kernel(self._state, self._prm, block.t, self.inputs_of(block), out)
        return out

    def flags_of(self, out: np.ndarray, t: np.ndarray) -> Flags:
        channel = out[OUT_CH0:] > 0.5 if self.signals else None
        return Flags(self.name, self.section, t, out[OUT_FLAG] > 0.5, out[OUT_S1],
                     self.threshold, channel, self.signals)  # fmt: skip

    def joined(self, t: np.ndarray, outs: Sequence[np.ndarray], record: TestRecord) -> Trace:
        out = outs[0] if len(outs) == 1 else np.concatenate(outs, axis=1)
        return self.summarise(self._trace(t, out), record)

    def _info(self) -> dict[str, float | str]:
        return {}

    def _trace(self, t: np.ndarray, out: np.ndarray) -> Trace:
        rows = compact_rows(out)  # the block is freed once the trace holds its rows
        extra = {f"flag.{s}": compact_flag(rows[OUT_CH0 + j]) for j, s in enumerate(self.signals)}
        extra["mu0"] = rows[OUT_MU0]
        n = t.size
        return Trace(
            diagnoser=self.name,
            section=self.section,
            t=t,
            estimate=constant_series(n, np.nan),
            variance=constant_series(n, np.nan),
            residual=rows[OUT_RES],
            normalised=rows[OUT_NORM],
            s1=rows[OUT_S1],
            s2=rows[OUT_S2],
            threshold=self.threshold,
            flag=compact_flag(rows[OUT_FLAG]),
            status=compact_status(rows[OUT_STATUS]),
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
