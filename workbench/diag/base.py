"""The diagnoser protocol and its outputs.

Every diagnoser (PI, KF-P, KF-T, redlines) runs on one branch (section) of a test, either sample by
sample (:meth:`Diagnoser.update`, for live use at the bench) or over a whole test
(:meth:`Diagnoser.run`), with the same numbers either way; both paths share one compiled kernel.

Output per sample (:class:`Step`) and per test (:class:`Trace`): the estimate (with its
variance where the method has one), the residual, the normalised residual, the CUSUM sums S1 and
S2 (paper Eq. 12), the threshold ``lambda * delta`` and the flag, plus a status code saying
whether the sample could be used.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple, Protocol

import numpy as np

from workbench.record import TestRecord

__all__ = ["Status", "Step", "Trace", "Diagnoser"]


class Status(IntEnum):
    """Why a sample was (not) used. Stored as int8 in a :class:`Trace`."""

    OK = 0
    MISSING = 1  # an input sample is NaN: the step is skipped (prediction only), no flag change
    NO_ROOT = 2  # P1 <= P2: no real square root in the orifice law; the sample is not used
    WARMUP = 3  # before the diagnoser is armed (before its start time or while converging)


class Step(NamedTuple):
    """One sample's output. Units are those of the estimated quantity (see :class:`Trace`).

    A named tuple: immutable and cheap to build on the streaming path (one per sample).
    """

    estimate: float
    variance: float
    residual: float
    normalised: float
    s1: float
    s2: float
    threshold: float
    flag: bool
    status: Status


@dataclass
class Trace:
    """One diagnoser's outputs over one test on one section, sample-aligned with ``t``.

    ``estimate`` is the estimated quantity named ``estimate_name`` in ``estimate_unit`` (``c``
    for PI, ``P2`` [Pa] for KF-P, ``T2`` [K] for KF-T; NaN for redlines); ``measured_channel``
    is the channel it is compared with, if any. ``extra`` holds further per-sample series
    (KF-P's ``d``, KF-T's ``H``, each redline channel's trip flag, ...), ``info`` scalar facts
    (the settings used, calibration results).
    """

    diagnoser: str
    section: str
    t: np.ndarray
    estimate: np.ndarray
    variance: np.ndarray
    residual: np.ndarray
    normalised: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    threshold: float
    flag: np.ndarray
    status: np.ndarray
    estimate_name: str = ""
    estimate_unit: str = ""
    measured_channel: str | None = None
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    info: Mapping[str, float | str] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """``"<diagnoser>/<section>"``, e.g. ``"KF-P/V2"``."""
        return f"{self.diagnoser}/{self.section}"

    @property
    def first_alarm_s(self) -> float | None:
        """Test time of the first raised flag [s], or ``None``."""
        idx = np.flatnonzero(self.flag)
        return float(self.t[idx[0]]) if idx.size else None

    @property
    def flagged_share(self) -> float:
        """Share of the samples with the flag raised (0..1)."""
        return float(np.mean(self.flag)) if self.flag.size else 0.0

    def step(self, i: int) -> Step:
        """The :class:`Step` of sample ``i``."""
        return Step(
            estimate=float(self.estimate[i]),
            variance=float(self.variance[i]),
            residual=float(self.residual[i]),
            normalised=float(self.normalised[i]),
            s1=float(self.s1[i]),
            s2=float(self.s2[i]),
            threshold=self.threshold,
            flag=bool(self.flag[i]),
            status=Status(int(self.status[i])),
        )


class Diagnoser(Protocol):
    """Per-sample protocol. Constructor arguments are settings only; learned state is private
    and rebuilt by :meth:`reset`."""

    name: str
    section: str

    def reset(self) -> None:
        """Forget all learned state: the next update behaves as the first."""

    def update(self, t_s: float, sample: Mapping[str, float]) -> Step:
        """One sample in (channel name -> SI value, NaN when missing), one step out."""

    def run(self, record: TestRecord) -> Trace:
        """The whole test in one call; same numbers as calling :meth:`update` on each sample."""
