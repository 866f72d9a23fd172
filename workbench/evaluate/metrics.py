"""Benchmark metrics as pure functions of (flags, t, ground truth, windows) (paper VII.F).

Conventions (see ``docs/benchmark.md``):

- ``t`` is test time [s] (relative to ignition), strictly increasing; ``flags`` is a boolean array
  aligned with ``t``. A flag value holds from its sample to the next one (zero-order hold); the
  last sample holds for one median sample period. Shares of time are therefore exact for any
  sample rate, uniform or not, and a window edge falling between samples is handled exactly.
- A window is a half-open interval ``[start_s, stop_s)`` of test time.
- The paper's windows (10 s, steady state, failure persistent) are, for a failure starting at
  ``onset_s``: the **nominal window** ``[onset_s - 10, onset_s)`` and the **failure window**
  ``[onset_s, onset_s + 10)``. The failure window starts at the onset, so a slow (2 s) transient
  is part of it, as in the paper's Fig. 11.
- Rates (gd, fd) are in percent; delays and lead times in seconds, NaN when undefined.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import WorkbenchError
from workbench.record import COMPONENT_FAULTS, Fault
from workbench.vocabulary import alarm_events as count_alarm_events

__all__ = [
    "WINDOW_S",
    "Windows",
    "paper_windows",
    "flag_share",
    "good_detection_rate",
    "false_detection_rate",
    "detection_delay",
    "lead_time",
    "alarm_events",
    "pre_onset_alarms",
    "sanity_check",
]

#: Length of the paper's steady-state scoring windows [s].
WINDOW_S = 10.0
#: Tolerance on onset times [s] (campaign time-base conversions round to 1 ns).
ONSET_TOL_S = 1e-6


@dataclass(frozen=True)
class Windows:
    """The scoring windows of one test, in test time [s], each half-open ``[start, stop)``."""

    nominal: tuple[float, float]
    failure: tuple[float, float] | None = None

    @property
    def onset_s(self) -> float | None:
        return None if self.failure is None else self.failure[0]


def paper_windows(onset_s: float, length_s: float = WINDOW_S) -> Windows:
    """Nominal window ``[onset - L, onset)`` and failure window ``[onset, onset + L)``."""
    return Windows(nominal=(onset_s - length_s, onset_s), failure=(onset_s, onset_s + length_s))


def _period(t: np.ndarray) -> float:
    """Hold duration of the last sample: the median sample period [s] (0 for one sample)."""
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def _overlapping(t: np.ndarray, start_s: float, stop_s: float) -> tuple[int, int]:
    """Index range ``[i0, i1)`` of the samples whose hold interval meets ``[start_s, stop_s)``.

    Found by bisection, so a metric costs O(window) and not O(test).
    """
    i0 = max(int(np.searchsorted(t, start_s, side="right")) - 1, 0)
    i1 = int(np.searchsorted(t, stop_s, side="left"))
    if i1 == t.size and t.size and start_s >= t[-1] and t[-1] + _period(t) <= start_s:
        return i1, i1  # the window starts after the last sample's hold
    return i0, max(i0, i1)


def _hold_ends(t: np.ndarray, i0: int, i1: int) -> np.ndarray:
    """End [s] of the hold interval of samples ``i0..i1-1`` (the next sample's time)."""
    if i1 < t.size:
        return t[i0 + 1 : i1 + 1]
    return np.append(t[i0 + 1 :], t[-1] + _period(t))


def _check_aligned(flags: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(flags, dtype=bool)
    tt = np.asarray(t, dtype=np.float64)
    if f.shape != tt.shape or tt.ndim != 1:
        raise ValueError(f"flags {f.shape} and t {tt.shape} must be 1-D and aligned")
    return f, tt


def flag_share(flags: np.ndarray, t: np.ndarray, window: tuple[float, float]) -> float:
    """Share (0..1) of the window's time with the flag raised (zero-order hold between samples).

    Only the part of the window covered by samples counts; NaN if no sample covers it.
    """
    f, tt = _check_aligned(flags, t)
    start_s, stop_s = window
    i0, i1 = _overlapping(tt, start_s, stop_s)
    if i1 <= i0:
        return math.nan
    t0, t1 = tt[i0:i1], _hold_ends(tt, i0, i1)
    overlap_s = np.clip(np.minimum(t1, stop_s) - np.maximum(t0, start_s), 0.0, None)
    covered_s = float(overlap_s.sum())
    if covered_s <= 0.0:
        return math.nan
    return float(overlap_s[f[i0:i1]].sum()) / covered_s


def good_detection_rate(flags: np.ndarray, t: np.ndarray, windows: Windows) -> float:
    """gd [%]: share of the failure window's time with the flag raised (paper VII.F)."""
    if windows.failure is None:
        return math.nan
    return 100.0 * flag_share(flags, t, windows.failure)


def false_detection_rate(flags: np.ndarray, t: np.ndarray, windows: Windows) -> float:
    """fd [%]: share of the nominal window's time with the flag raised (paper VII.F)."""
    return 100.0 * flag_share(flags, t, windows.nominal)


def detection_delay(
    flags: np.ndarray, t: np.ndarray, onset_s: float, until_s: float | None = None
) -> float:
    """Detection delay [s]: time from ``onset_s`` to the first raised flag at or after it.

    A flag already raised at the onset (a false alarm still standing) counts as delay 0: the
    bench is in alarm when the failure starts. Samples after ``until_s`` are ignored. NaN when
    the flag is never raised in ``[onset_s, until_s)``.
    """
    f, tt = _check_aligned(flags, t)
    stop_s = math.inf if until_s is None else until_s
    # The sample whose hold interval contains the onset already covers it.
    i0, i1 = _overlapping(tt, onset_s, stop_s)
    idx = np.flatnonzero(f[i0:i1])
    if idx.size == 0:
        return math.nan
    return max(0.0, float(tt[i0 + idx[0]]) - onset_s)


def lead_time(delay_s: float, baseline_delay_s: float) -> float:
    """Lead time [s] over the baseline (redlines): how much earlier the diagnoser alarms.

    Positive = earlier than the baseline. NaN when either never detects (see
    ``docs/benchmark.md``: the redline's miss is reported in its own column).
    """
    if math.isnan(delay_s) or math.isnan(baseline_delay_s):
        return math.nan
    return baseline_delay_s - delay_s


def alarm_events(flags: np.ndarray, t: np.ndarray, window: tuple[float, float]) -> int:
    """Number of alarm events in the window: rising edges of the flag inside it, plus one if the
    flag is already raised when the window starts."""
    f, tt = _check_aligned(flags, t)
    i0, i1 = _overlapping(tt, *window)
    return count_alarm_events(f[i0:i1])


def pre_onset_alarms(
    flags: np.ndarray, t: np.ndarray, fault: Fault | None, armed_from_s: float
) -> float:
    """False alarms of a faulty test: alarm events in ``[armed_from_s, onset)`` (the test is
    still nominal there; the bench would have been stopped). NaN for a test without a fault or
    an onset before ``armed_from_s``."""
    if fault is None or not fault.onset_s > armed_from_s:
        return math.nan
    return float(alarm_events(flags, t, (armed_from_s, fault.onset_s)))


def sanity_check(
    faults: Sequence[Fault],
    t: np.ndarray,
    windows: Windows,
    *,
    source: str | Path | None = None,
    steady_from_s: float | None = None,
) -> None:
    """Reject malformed ground truth with a precise :class:`WorkbenchError`.

    Checks: at most one component failure (L1-L3) per scored test; its onset and transient are
    finite and non-negative; its intensity is in (0, 1]; the failure window starts at the onset;
    both windows are non-empty, lie inside the test's samples, and (if ``steady_from_s`` is
    given) the nominal window starts after the steady state is reached.
    """
    tt = np.asarray(t, dtype=np.float64)
    if tt.size < 2 or not np.all(np.diff(tt) > 0):
        raise WorkbenchError(source, "time base must hold at least two strictly increasing samples")
    t_first, t_last = float(tt[0]), float(tt[-1])
    failures = [f for f in faults if f.kind in COMPONENT_FAULTS]
    if len(failures) > 1:
        kinds = ", ".join(f"{f.kind}@{f.onset_s:g}s" for f in failures)
        raise WorkbenchError(
            source,
            f"ground truth holds {len(failures)} failures ({kinds}); "
            "a scored test holds at most one",
        )
    for f in failures:
        if not math.isfinite(f.onset_s):
            raise WorkbenchError(source, f"{f.kind} onset_s is not finite ({f.onset_s})")
        if not (math.isfinite(f.transient_s) and f.transient_s >= 0.0):
            raise WorkbenchError(
                source, f"{f.kind} transient_s must be >= 0 s, got {f.transient_s}"
            )
        if not (0.0 < f.intensity <= 1.0):
            raise WorkbenchError(source, f"{f.kind} intensity must be in (0, 1], got {f.intensity}")
        if not (t_first <= f.onset_s <= t_last):
            raise WorkbenchError(
                source,
                f"{f.kind} onset {f.onset_s:g} s lies outside the test [{t_first:g}, {t_last:g}] s",
            )
        if windows.failure is None:
            raise WorkbenchError(
                source, f"a {f.kind} failure is in the truth but no failure window was given"
            )
        if abs(windows.failure[0] - f.onset_s) > ONSET_TOL_S:
            raise WorkbenchError(
                source,
                f"failure window starts at {windows.failure[0]:g} s, "
                f"not at the {f.kind} onset {f.onset_s:g} s",
            )
    if not failures and windows.failure is not None:
        raise WorkbenchError(source, "a failure window was given but the truth holds no failure")
    named = [("nominal", windows.nominal)]
    if windows.failure is not None:
        named.append(("failure", windows.failure))
    for name, (start_s, stop_s) in named:
        if not stop_s > start_s:
            raise WorkbenchError(source, f"{name} window [{start_s:g}, {stop_s:g}) s is empty")
        if start_s < t_first or stop_s > t_last:
            raise WorkbenchError(
                source,
                f"{name} window [{start_s:g}, {stop_s:g}) s does not fit "
                f"in the test [{t_first:g}, {t_last:g}] s",
            )
    if steady_from_s is not None and windows.nominal[0] < steady_from_s:
        raise WorkbenchError(
            source,
            f"nominal window starts at {windows.nominal[0]:g} s, before "
            f"the steady state ({steady_from_s:g} s)",
        )


def any_flag(flags: Iterable[np.ndarray]) -> np.ndarray:
    """Element-wise OR of aligned flag arrays (e.g. every redline of a test)."""
    out: np.ndarray | None = None
    for f in flags:
        out = np.asarray(f, dtype=bool).copy() if out is None else out | np.asarray(f, bool)
    if out is None:
        raise ValueError("no flags given")
    return out
