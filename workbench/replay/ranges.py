"""Initial y ranges of the replay plots: around the operating point, not the whole test.

A channel's full range spans the start-up and the shutdown (a pressure from 1 to 30 bar), which
flattens what happens during the firing: a stuck sensor looks like a noisy one. The range of a
plot is that of the data while the engine fires steadily, with a margin.
"""

from __future__ import annotations

import numpy as np

from workbench.record import TestRecord

__all__ = ["steady_window", "operating_range"]

#: Seconds left out after the firing starts (start-up transient).
SETTLE_S = 2.0


def steady_window(record: TestRecord, channel: str = "chamber.Pc") -> tuple[float, float]:
    """Test-time window [s] of the steady firing: from ``SETTLE_S`` after the chamber pressure
    first exceeds half its maximum to the last sample above it (the whole test from ignition +
    ``SETTLE_S`` on when there is no chamber pressure)."""
    t = record.t
    if channel in record:
        pc = np.asarray(record[channel], dtype=np.float64)
        if np.isfinite(pc).any():
            firing = np.flatnonzero(pc > 0.5 * np.nanmax(pc))
            if firing.size > 1 and t[firing[-1]] - t[firing[0]] > 2 * SETTLE_S:
                return float(t[firing[0]] + SETTLE_S), float(t[firing[-1]])
    return float(min(SETTLE_S, t[-1])), float(t[-1])


def operating_range(
    t: np.ndarray,
    x: np.ndarray,
    window: tuple[float, float],
    *,
    margin: float = 0.15,
    min_rel_span: float = 2e-3,
) -> tuple[float, float] | None:
    """The y range of ``x`` over ``window`` [s]: its 0.1 %-99.9 % quantiles widened by
    ``margin`` of their span on each side, at least ``min_rel_span`` of the level wide (so
    that a flat, stuck signal shows flat in the middle of a narrow range, not as noise);
    ``None`` without finite values."""
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    inside = (t >= window[0]) & (t <= window[1]) & np.isfinite(x)
    if not inside.any():
        inside = np.isfinite(x)
        if not inside.any():
            return None
    lo, hi = (float(v) for v in np.quantile(x[inside], [0.001, 0.999]))
    span = hi - lo
    floor = min_rel_span * max(abs(lo), abs(hi), 1e-12)
    if span < floor:
        mid = 0.5 * (lo + hi)
        return mid - floor, mid + floor
    return lo - margin * span, hi + margin * span
