"""Shared machinery of the kernel-backed CUSUM diagnosers (PI, KF-P, KF-T, ...).

A diagnoser is built from its settings only (hyperparameters); its learned state is a private
float64 vector rebuilt by :meth:`KernelDiagnoser.reset`. :meth:`update` calls the compiled
``*_step`` kernel on one sample, :meth:`run` the compiled ``*_run`` loop over the whole test,
which calls the same step: the numbers are identical either way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields, replace
from typing import ClassVar, TypeVar

import numpy as np

from workbench.channels import branch_channel
from workbench.diag import kernels as k
from workbench.diag.base import (
    SAMPLE_FIELDS,
    Diagnoser,
    Flags,
    Status,
    Step,
    Trace,
    compact_flag,
    compact_rows,
    compact_status,
)
from workbench.diag.settings_base import CusumSettings, General, ReferenceSettings
from workbench.diag.slots import Layout
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

__all__ = ["KernelDiagnoser", "armed_seconds", "make_step"]

_STATUS = tuple(Status)
C = TypeVar("C", bound=CusumSettings)
# the output row starts with the Step's first six fields, in the same order (read by position)
if k.OUT.indices(*SAMPLE_FIELDS[:6]) != tuple(range(6)):
    raise ImportError("kernel output row and Step disagree on the field order")
_FLAG, _STATUS_AT, _X1, _X1VAR = k.OUT_FLAG, k.OUT_STATUS, k.OUT_X1, k.OUT_X1VAR


def make_step(row: list[float], threshold: float, extra: dict[str, float] | None = None) -> Step:
    """A :class:`Step` from a kernel output row (as a list) and the extra series' values."""
    return Step(
        row[0],
        row[1],
        row[2],
        row[3],
        row[4],
        row[5],
        threshold,
        row[_FLAG] > 0.5,
        _STATUS[int(row[_STATUS_AT])],
        {} if extra is None else extra,
    )


def armed_seconds(t: np.ndarray, general: General) -> float:
    """Duration [s] of the test inside the arming window."""
    if t.size < 2:
        return 0.0
    lo = max(float(t[0]), general.start_s)
    hi = min(float(t[-1]), general.stop_s)
    return max(hi - lo, 0.0)


class KernelDiagnoser(Diagnoser[C]):
    """Base of the compiled CUSUM diagnosers: subclasses name their kernels, signals, state
    size and parameter layout (the CUSUM block first, see :mod:`kernels`) and fill their own
    parameter slots in :meth:`parameters`; a slot left unfilled is an error at construction."""

    has_cusum: ClassVar[bool] = True
    measured_signal: ClassVar[str | None]
    estimate_name: ClassVar[str]
    estimate_unit: ClassVar[str]
    extra_names: ClassVar[tuple[str, str]]
    n_state: ClassVar[int]
    prm_layout: ClassVar[Layout]
    step_kernel: ClassVar[Callable[..., None]]
    run_kernel: ClassVar[Callable[..., None]]
    #: Settings field holding the archive's nominal value of the parameter each test
    #: identifies as its own reference (``c_ref``, ``d0``, ``H0``), and its name in reports.
    reference_field: ClassVar[str | None] = None
    reference_name: ClassVar[str] = ""
    #: Offset of the arming block in the state vector.
    arm_offset: ClassVar[int] = k.X_KF_ARM
    #: Channels (full names, not branch signals) read after the signals when present; NaN
    #: when absent (KF-T's ``chamber.Pc``: the operating point).
    optional_channels: ClassVar[tuple[str, ...]] = ()

    def __init__(self, section: str, settings: C, general: General | None = None) -> None:
        super().__init__(section, settings, general)
        self.required = self.channels
        self.channels = self.channels + self.optional_channels
        self._prm = self.parameters()
        self.prm_layout.check_filled(self._prm, f"{self.name}/{section}")
        self.threshold = float(settings.lambda_ * settings.delta)
        self._state = np.zeros(self.n_state)
        self._out = np.zeros(k.N_OUT)
        self.reset()

    # --- to be provided by subclasses ---------------------------------------------------
    def parameters(self) -> np.ndarray:
        """The kernel's parameter vector: NaN, the CUSUM block filled; subclasses fill theirs."""
        s, g = self.settings, self.general
        prm = self.prm_layout.empty()
        prm[k.P_MU0], prm[k.P_DELTA], prm[k.P_LAM] = s.mu0, s.delta, s.lambda_
        prm[k.P_PERSIST], prm[k.P_START], prm[k.P_STOP] = s.persist_s, g.start_s, g.stop_s
        prm[k.P_SIGMA] = s.sigma
        if isinstance(s, ReferenceSettings):
            lay = self.prm_layout
            for slot in k.ARM_SLOTS:
                prm[lay[slot]] = float(getattr(s, slot))
        return prm

    def _init_state(self) -> None:
        k.kf_init(self._state)

    # --- protocol -----------------------------------------------------------------------
    def reset(self) -> None:
        """Forget all learned state: the next update behaves as the first."""
        self._init_state()

    def update(self, t_s: float, sample: Mapping[str, float]) -> Step:
        """One sample (channel -> SI value; absent or NaN = missing) in, one step out."""
        nan = float("nan")
        values = [float(sample.get(c, nan)) for c in self.channels]
        type(self).step_kernel(self._state, self._prm, float(t_s), *values, self._out)
        row = self._out.tolist()
        x1, x1var = self.extra_names
        return make_step(row, self.threshold, {x1: row[_X1], x1var: row[_X1VAR]})

    def run(self, record: TestRecord) -> Trace:
        """The whole test (from the current state; call :meth:`reset` first for a fresh run)."""
        missing = [c for c in self.required if c not in record]
        if missing:
            raise WorkbenchError(
                None, f"{self.name}/{self.section}: the test has no channel {', '.join(missing)}"
            )
        trace = self._trace(record.t, self.advance(record))
        if self.facts:
            trace.info = {**trace.info, **self.reference_info()}
        return trace

    def advance(self, block: TestRecord) -> np.ndarray:
        """The kernel's output rows over the next block (``OUT_*`` of :mod:`kernels`)."""
        rows = self.rows_in(block)
        data = block.data
        out = np.empty((k.N_OUT, block.n_samples))
        absent = np.full(block.n_samples, np.nan) if -1 in rows else data[0]
        inputs = [data[i] if i >= 0 else absent for i in rows]
        type(self).run_kernel(self._state, self._prm, block.t, *inputs, out)
        return out

    def flags_of(self, out: np.ndarray, t: np.ndarray) -> Flags:
        return Flags(self.name, self.section, t, out[_FLAG] > 0.5, out[k.OUT_S1], self.threshold)

    def joined(self, t: np.ndarray, outs: Sequence[np.ndarray], record: TestRecord) -> Trace:
        out = outs[0] if len(outs) == 1 else np.concatenate(outs, axis=1)
        return self.summarise(self._trace(t, out), record)

    def reference_info(self) -> dict[str, float | str]:
        """The test's own reference as identified so far and the between-test check against
        the archive: ``reference`` (NaN before the reference window ended), ``armed_at_s``,
        ``armed_by`` (``settled`` or ``bound``), ``reference_dev`` (relative deviation from
        the archive's nominal value), ``reference_z`` (in units of the archive's spread of
        per-test references), ``between_test`` (one sentence) and ``between_test_outside``
        (1.0 when the deviation is outside the 99.7 % prediction interval of a new nominal
        test: ``t(n - 1) * spread * sqrt(1 + 1 / n)`` over the archive's ``n`` tests, Student's
        t because the spread is itself estimated on few tests)."""
        if self.reference_field is None:
            return {}
        st = self._state
        ka = self.arm_offset
        if st[ka + k.A_PHASE] != k.PH_MONITOR:
            return {"reference": float("nan"), "armed_at_s": float("nan"), "armed_by": "never"}
        ref = float(st[ka + k.A_REF])
        nominal = float(getattr(self.settings, self.reference_field))
        spread = float(getattr(self.settings, "ref_spread", 0.0))
        dev = ref / nominal - 1.0 if nominal else float("nan")
        z = dev / spread if spread > 0.0 else float("nan")
        n = float(getattr(self.settings, "ref_tests", 0.0))
        limit = prediction_limit(n) if n >= 2 else float("nan")
        where = "above" if dev >= 0 else "below"
        sentence = (
            f"{self.reference_name} on {self.section} is {abs(dev) * 100:.1f} % {where} the "
            "archive's nominal"
        )
        if spread > 0.0:
            sentence += f" ({abs(z):.1f} x its spread of {spread * 100:.1f} %)"
        return {
            "reference": ref,
            "armed_at_s": float(st[ka + k.A_TARMED]),
            "armed_by": "bound" if st[ka + k.A_BOUND] > 0.5 else "settled",
            "reference_dev": dev,
            "reference_z": z,
            "between_test": sentence,
            "between_test_limit": limit,
            "between_test_outside": 1.0 if abs(z) > limit else 0.0,
        }

    def _facts(self, t: np.ndarray, status: np.ndarray) -> dict[str, float | str]:
        """The per-test facts of a run over times ``t`` with sample statuses ``status``."""
        s, g = self.settings, self.general
        # mean rate [Hz] (a median over 150 000 intervals per trace would cost more than PI)
        rate = (t.size - 1) / float(t[-1] - t[0]) if t.size > 1 and t[-1] > t[0] else g.rate_hz
        info: dict[str, float | str] = {f.name: float(getattr(s, f.name)) for f in fields(s)}
        info["rate_hz"] = rate
        armed_s = armed_seconds(t, g)
        info["armed_s"] = armed_s
        info["expected_false_alarms"] = s.expected_false_alarms(rate, armed_s)
        info["n_missing"] = float(np.count_nonzero(status == Status.MISSING))
        info["n_no_root"] = float(np.count_nonzero(status == Status.NO_ROOT))
        return info

    def summarise(self, trace: Trace, record: TestRecord) -> Trace:
        info = {**self._facts(trace.t, trace.status), **self.reference_info()}
        return replace(trace, info=info)

    def _trace(self, t: np.ndarray, out: np.ndarray) -> Trace:
        rows = compact_rows(out)  # the block is freed once the trace holds its rows
        status = compact_status(rows[k.OUT_STATUS])
        info = self._facts(t, status) if self.facts else {}
        measured = (
            branch_channel(self.section, self.measured_signal) if self.measured_signal else None
        )
        return Trace(
            diagnoser=self.name,
            section=self.section,
            t=t,
            estimate=rows[k.OUT_EST],
            variance=rows[k.OUT_VAR],
            residual=rows[k.OUT_RES],
            normalised=rows[k.OUT_NORM],
            s1=rows[k.OUT_S1],
            s2=rows[k.OUT_S2],
            threshold=self.threshold,
            flag=compact_flag(rows[k.OUT_FLAG]),
            status=status,
            estimate_name=self.estimate_name,
            estimate_unit=self.estimate_unit,
            measured_channel=measured,
            extra={self.extra_names[0]: rows[k.OUT_X1], self.extra_names[1]: rows[k.OUT_X1VAR]},
            info=info,
        )


def prediction_limit(n_tests: float, coverage: float = 0.9973) -> float:
    """Half-width, in spreads, of the two-sided ``coverage`` prediction interval of one new
    value from ``n_tests`` values whose std is the spread: ``t(n - 1) sqrt(1 + 1 / n)``."""
    from scipy.special import stdtrit  # the Student-t quantile (scipy.stats: 1.5 s to import)

    n = float(n_tests)
    return float(stdtrit(n - 1.0, 0.5 + coverage / 2.0) * math.sqrt(1.0 + 1.0 / n))
