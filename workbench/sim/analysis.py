"""Small helpers to read simulated (or archived) records: window means, settling times."""

from __future__ import annotations

import numpy as np

from workbench.record import TestRecord

__all__ = ["window_mean", "settling_time_s"]


def window_mean(record: TestRecord, channel: str, t0_s: float, t1_s: float) -> float:
    """Mean of ``channel`` over test time ``[t0_s, t1_s)``, ignoring missing samples."""
    mask = (record.t >= t0_s) & (record.t < t1_s)
    return float(np.nanmean(record[channel][mask]))


def settling_time_s(
    record: TestRecord,
    channel: str,
    onset_s: float,
    share: float = 0.9,
    before_s: float = 0.5,
    after: tuple[float, float] = (2.5, 3.0),
) -> float:
    """Time after ``onset_s`` [s] for ``channel`` to cover ``share`` of its change.

    The change is measured between the mean over ``before_s`` seconds before the onset and the
    mean over test time ``onset_s + after`` (a window where the new steady state is reached).
    """
    v0 = window_mean(record, channel, onset_s - before_s, onset_s)
    v1 = window_mean(record, channel, onset_s + after[0], onset_s + after[1])
    y = record[channel]
    k0 = int(np.searchsorted(record.t, onset_s))
    progress = (y[k0:] - v0) / (v1 - v0)
    k = int(np.argmax(progress >= share))
    return float(record.t[k0 + k] - onset_s)
