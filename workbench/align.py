"""Alignment of channels sampled at different rates onto one common time base.

Method (documented in ``docs/formats.md``): the common base is the time stamps of the fastest
channel (or a uniform grid at a requested rate). Every other channel is resampled by **zero-order
hold**: at each common time the channel's latest sample at or before it is used, which is what a
real-time monitor would have seen (no value from the future leaks in). Before a channel's first
sample, and where its latest sample is older than ``max_hold_periods`` of its own sample
periods (a gap in the acquisition), the value is NaN (missing).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["align_streams"]


def _median_period(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else np.inf


def align_streams(
    streams: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    rate_hz: float | None = None,
    max_hold_periods: float = 2.0,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Align ``{name: (t_s, values)}`` onto one time base.

    Returns ``(t, data, names)`` with ``data`` of shape ``(len(names), len(t))``. Each ``t_s``
    must be strictly increasing (the caller checks and names the file). Streams that already
    share the common base are copied as they are (no resampling).
    """
    names = tuple(streams)
    if not names:
        return np.empty(0), np.empty((0, 0)), ()
    periods: dict[int, float] = {}  # streams sharing one time array are measured once

    def period(name: str) -> float:
        ts = streams[name][0]
        if id(ts) not in periods:
            periods[id(ts)] = _median_period(np.asarray(ts))
        return periods[id(ts)]

    if rate_hz is None:
        fastest = min(names, key=period)
        base = np.asarray(streams[fastest][0], dtype=np.float64)
    else:
        t0 = min(float(np.asarray(streams[n][0])[0]) for n in names)
        t1 = max(float(np.asarray(streams[n][0])[-1]) for n in names)
        base = t0 + np.arange(int(np.floor((t1 - t0) * rate_hz + 1e-9)) + 1) / rate_hz
    data = np.empty((len(names), base.size))  # every row is written below (one pass)
    for k, name in enumerate(names):
        ts = np.asarray(streams[name][0], dtype=np.float64)
        vs = np.asarray(streams[name][1])  # float32 or float64; cast on assignment
        if ts is base or (ts.size == base.size and np.array_equal(ts, base)):
            data[k] = vs
            continue
        data[k] = np.nan
        idx = np.searchsorted(ts, base, side="right") - 1  # latest sample at or before
        ok = idx >= 0
        held = np.where(ok, base - ts[np.clip(idx, 0, None)], np.inf)
        ok &= held <= max_hold_periods * period(name) + 1e-12
        data[k, ok] = vs[idx[ok]]
    return base, data, names
