"""Summaries of test records for ``workbench info``: duration, rate, channel ranges, truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.channels import si_unit
from workbench.record import Fault, TestRecord
from workbench.vocabulary import fault_text

__all__ = ["ChannelSummary", "TestSummary", "summarise", "merge_channels", "describe_fault"]


@dataclass(frozen=True)
class ChannelSummary:
    """One channel: SI unit, value range over the valid samples, share of missing samples [%]."""

    name: str
    unit: str
    min: float
    max: float
    missing_pct: float
    n_samples: int


@dataclass(frozen=True)
class TestSummary:
    """One test: time span (test time [s]), median rate [Hz], channels, metadata."""

    __test__ = False

    test_id: str
    t_start_s: float
    t_stop_s: float
    duration_s: float
    rate_hz: float
    n_samples: int
    channels: tuple[ChannelSummary, ...]
    nominal: bool | None
    faults: tuple[Fault, ...]
    operating_point: str


def _channel(record: TestRecord, name: str) -> ChannelSummary:
    values = record[name]
    valid = np.isfinite(values)
    n = values.size
    n_valid = int(valid.sum())
    lo = float(values[valid].min()) if n_valid else float("nan")
    hi = float(values[valid].max()) if n_valid else float("nan")
    return ChannelSummary(
        name=name,
        unit=si_unit(name) or "",
        min=lo,
        max=hi,
        missing_pct=100.0 * (n - n_valid) / n if n else 100.0,
        n_samples=n,
    )


def summarise(record: TestRecord) -> TestSummary:
    """The summary of one record."""
    m = record.meta
    op = m.operating_point
    return TestSummary(
        test_id=m.test_id,
        t_start_s=float(record.t[0]) if record.n_samples else float("nan"),
        t_stop_s=float(record.t[-1]) if record.n_samples else float("nan"),
        duration_s=record.duration_s,
        rate_hz=record.sample_rate_hz,
        n_samples=record.n_samples,
        channels=tuple(_channel(record, c) for c in record.channels),
        nominal=m.nominal,
        faults=m.faults,
        operating_point="" if op is None else f"Pc {op.pc_bar:g} bar, MR {op.mr:g}",
    )


def merge_channels(summaries: list[TestSummary]) -> tuple[ChannelSummary, ...]:
    """Channel ranges over several tests (union of channels, in order of first appearance)."""
    merged: dict[str, ChannelSummary] = {}
    for s in summaries:
        for c in s.channels:
            old = merged.get(c.name)
            if old is None:
                merged[c.name] = c
                continue
            n = old.n_samples + c.n_samples
            missing = (old.missing_pct * old.n_samples + c.missing_pct * c.n_samples) / n
            merged[c.name] = ChannelSummary(
                name=c.name,
                unit=c.unit,
                min=float(np.fmin(old.min, c.min)),
                max=float(np.fmax(old.max, c.max)),
                missing_pct=missing,
                n_samples=n,
            )
    return tuple(merged.values())


def describe_fault(f: Fault) -> str:
    """One line: ``L3 V2 at 16.000 s, quick (0.01 s), intensity 0.5``.

    A sensor fault names its channel and has no transient type (``drift V3.T_out at 30.000 s,
    intensity 0.05``).
    """
    return fault_text(f, details=True)
