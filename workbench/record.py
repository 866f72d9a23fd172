"""The in-memory test record: one firing test, its channels and its metadata.

Conventions (see ``docs/formats.md``):

- ``t`` is the common time base in seconds **relative to ignition** (test time; negative before
  ignition), float64, strictly increasing. ``meta.ignition_s`` is the ignition time in the
  file's own time base, so file time = ``t + meta.ignition_s``.
- ``data`` has shape ``(n_channels, n_samples)``, float64, SI units; each channel is a contiguous
  row. A missing sample (dropout) is NaN; :meth:`TestRecord.valid` is the validity mask.
- ``states`` holds text channels (a bench state column ``PREP``/``FIRING``, an MDF4 text
  channel) on the same time base: ``{name: array of str}`` of ``n_samples`` each, ``""`` where
  missing. They are carried along but no diagnoser reads them.
- Fault times in :class:`Fault` are in test time too; ``campaign.toml`` stores them in the file's
  time base and the campaign layer converts.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from workbench.vocabulary import COMPONENT_FAULTS, FAULT_KINDS, SENSOR_FAULTS

__all__ = [
    "OperatingPoint",
    "Fault",
    "TestMeta",
    "TestRecord",
    "DROPPED_TIME_STAMPS",
    "COMPONENT_FAULTS",  # the fault vocabulary, re-exported from workbench.vocabulary
    "FAULT_KINDS",
    "SENSOR_FAULTS",
]


@dataclass(frozen=True)
class OperatingPoint:
    """Target operating point of a firing: chamber pressure [bar] and mixture ratio O/F [-]."""

    pc_bar: float
    mr: float


@dataclass(frozen=True)
class Fault:
    """Ground truth (simulated test) or annotation (archived test) of one fault.

    ``onset_s`` is in test time (s after ignition); ``transient_s`` is the ramp duration
    (0.01 quick/A, 2.0 slow/B); ``intensity`` is the fraction of the nominal value
    (0.1 low, 0.3 mid, 0.5 max) for L1-L3, or the fault's size in the channel's SI unit for a
    bias (unit) or drift (unit/s). ``channel`` names the sensor for a sensor fault.
    """

    kind: str
    section: str
    onset_s: float
    transient_s: float = 0.01
    intensity: float = 0.5
    channel: str | None = None

    @property
    def is_sensor_fault(self) -> bool:
        return self.kind in SENSOR_FAULTS

    def shifted(self, dt_s: float) -> Fault:
        """The same fault with its onset moved by ``dt_s`` seconds (time-base conversion).

        The result is rounded to 1 ns so that test time -> file time -> test time gives back
        the same float (``0.7 + 2.0 - 2.0`` would otherwise be ``0.7000000000000002``).
        """
        return replace(self, onset_s=round(self.onset_s + dt_s, 9))


#: ``TestMeta.extra`` key: samples a reader dropped because their time stamp was not after the
#: previous ones (:func:`workbench.io.read_test_file`; reported by the screening).
DROPPED_TIME_STAMPS = "dropped_time_stamps"


@dataclass(frozen=True)
class TestMeta:
    """Metadata of one test. ``nominal`` is True (ran without anomaly), False, or None (unknown)."""

    __test__ = False  # not a pytest test class despite the name

    campaign: str = ""
    test_id: str = ""
    ignition_s: float = 0.0
    nominal: bool | None = None
    operating_point: OperatingPoint | None = None
    faults: tuple[Fault, ...] = ()
    extra: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))


class TestRecord:
    """One test: a common time base, channels in SI units, and metadata. Immutable by convention."""

    __slots__ = ("t", "data", "channels", "meta", "states", "_index")
    __test__ = False  # not a pytest test class despite the name

    def __init__(
        self,
        t: np.ndarray,
        data: np.ndarray,
        channels: Iterable[str],
        meta: TestMeta | None = None,
        states: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        self.t = np.ascontiguousarray(t, dtype=np.float64)
        self.data = np.ascontiguousarray(data, dtype=np.float64)
        self.channels = tuple(channels)
        self.meta = meta if meta is not None else TestMeta()
        if self.t.ndim != 1:
            raise ValueError("t must be one-dimensional")
        if self.data.shape != (len(self.channels), self.t.size):
            raise ValueError(
                f"data shape {self.data.shape} does not match "
                f"{len(self.channels)} channels x {self.t.size} samples"
            )
        if len(set(self.channels)) != len(self.channels):
            raise ValueError("duplicate channel names")
        self._index = {name: i for i, name in enumerate(self.channels)}
        self.states: dict[str, np.ndarray] = {k: np.asarray(v) for k, v in (states or {}).items()}
        for name, values in self.states.items():
            if values.shape != self.t.shape:
                raise ValueError(f"state {name!r} has {values.size} samples, not {self.t.size}")

    # --- access -------------------------------------------------------------------------
    @property
    def index(self) -> Mapping[str, int]:
        """Channel name -> its row in :attr:`data` (read-only use)."""
        return self._index

    def __getitem__(self, channel: str) -> np.ndarray:
        """Samples of ``channel`` (SI units, NaN where missing); a read-only view."""
        row = self.data[self._index[channel]]
        row.flags.writeable = False
        return row

    def __contains__(self, channel: object) -> bool:
        return channel in self._index

    def valid(self, channel: str) -> np.ndarray:
        """Validity mask of ``channel``: True where the sample is present (not NaN)."""
        return np.isfinite(self.data[self._index[channel]])

    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0

    @property
    def sample_rate_hz(self) -> float:
        """Median sample rate [Hz] of the time base (NaN for fewer than two samples)."""
        if self.t.size < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))

    @property
    def file_time(self) -> np.ndarray:
        """Time base in the file's own time base [s] (``t + ignition_s``)."""
        return self.t + self.meta.ignition_s

    # --- derived records --------------------------------------------------------------
    def with_meta(self, **changes: Any) -> TestRecord:
        """A record sharing the data, with some metadata fields replaced."""
        return TestRecord(
            self.t, self.data, self.channels, replace(self.meta, **changes), self.states
        )

    def select(self, channels: Iterable[str]) -> TestRecord:
        """A record with only ``channels``, in that order."""
        names = tuple(channels)
        rows = [self._index[c] for c in names]
        return TestRecord(self.t, self.data[rows], names, self.meta, self.states)

    def slice_time(self, start_s: float, stop_s: float) -> TestRecord:
        """Samples with ``start_s <= t < stop_s`` (test time)."""
        i0, i1 = np.searchsorted(self.t, [start_s, stop_s], side="left")
        states = {k: v[i0:i1] for k, v in self.states.items()}
        return TestRecord(self.t[i0:i1], self.data[:, i0:i1], self.channels, self.meta, states)

    def equals(self, other: TestRecord) -> bool:
        """Bit-exact equality of time base, channel names, data (NaN equal to NaN) and metadata."""
        return (
            self.channels == other.channels
            and np.array_equal(self.t, other.t)
            and np.array_equal(self.data, other.data, equal_nan=True)
            and self.meta == other.meta
        )

    def __repr__(self) -> str:
        m = self.meta
        return (
            f"TestRecord({m.campaign}/{m.test_id}: {len(self.channels)} channels x "
            f"{self.n_samples} samples, {self.duration_s:.3f} s)"
        )
