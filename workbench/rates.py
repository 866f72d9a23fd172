"""Effective sample rate of each channel: fresh samples and held ones.

A multi-rate acquisition exported on one time base writes its slow channels **held**: the last
acquired value repeats until the next one (zero-order hold, as :func:`workbench.align.align_streams`
also aligns natively multi-rate files). A held sample carries no new information: noise
estimated over it is too small (its first differences are zero) and a filter updated on it
counts the same measurement several times.

Detection, per channel (NaN samples are neither fresh nor held):

1. a sample is *changed* when it differs from the previous valid sample;
2. the hold ``m`` is the median number of record samples between changed samples (1 for a
   channel sampled at the record's rate; a noisy channel always changes);
3. with ``m > 1`` the fresh samples are those on the acquisition grid ``k = k0 (mod m)``, the
   phase ``k0`` being the most common phase of the changed samples (a fresh value that happens
   to equal the previous one is still fresh); with ``m = 1`` every valid sample is fresh;
4. the effective rate is ``record rate / m`` [Hz].

For streams with their own time bases (a natively multi-rate file before alignment) the rate is
the stream's own median rate, divided by its hold if it is itself held.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from workbench.record import TestRecord

__all__ = ["ChannelRate", "channel_rate", "channel_rates", "fresh_mask", "stream_rates_hz"]


@dataclass(frozen=True)
class ChannelRate:
    """One channel's acquisition: effective rate [Hz], samples per acquisition ``hold`` (1: not
    held), and ``fresh`` (True where the sample is a new acquisition)."""

    name: str
    rate_hz: float
    hold: int
    fresh: np.ndarray

    @property
    def held(self) -> bool:
        return self.hold > 1


def _hold_and_fresh(values: np.ndarray) -> tuple[int, np.ndarray]:
    y = np.asarray(values, dtype=np.float64)
    valid = np.isfinite(y)
    idx = np.flatnonzero(valid)
    if idx.size < 3:
        return 1, valid.copy()
    v = y[idx]
    changed = np.concatenate(([True], v[1:] != v[:-1]))
    at = idx[changed]
    if at.size < 3:
        return 1, valid.copy()
    m = max(1, int(round(float(np.median(np.diff(at))))))
    if m == 1:
        return 1, valid.copy()
    phase = int(np.bincount(at % m, minlength=m).argmax())
    fresh = valid & (np.arange(y.size) % m == phase)
    return m, fresh


def channel_rate(record: TestRecord, name: str) -> ChannelRate:
    """The acquisition of channel ``name`` of ``record`` (see the module docstring)."""
    m, fresh = _hold_and_fresh(record[name])
    return ChannelRate(name, record.sample_rate_hz / m, m, fresh)


def channel_rates(record: TestRecord) -> dict[str, ChannelRate]:
    """:func:`channel_rate` of every channel, in the record's order."""
    return {name: channel_rate(record, name) for name in record.channels}


def fresh_mask(record: TestRecord, name: str) -> np.ndarray:
    """True where channel ``name`` holds a fresh (newly acquired) valid sample."""
    return channel_rate(record, name).fresh


def stream_rates_hz(streams: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """Effective rate [Hz] of each ``{name: (t_s, values)}`` stream on its own time base."""
    out: dict[str, float] = {}
    for name, (t_s, values) in streams.items():
        t = np.asarray(t_s, dtype=np.float64)
        if t.size < 2:
            out[name] = float("nan")
            continue
        m, _ = _hold_and_fresh(np.asarray(values))
        out[name] = 1.0 / float(np.median(np.diff(t))) / m
    return out
