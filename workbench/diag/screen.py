"""Screening of the samples: data-quality events told apart from anomalies of the firing.

The stage between reading and the diagnosers (:data:`workbench.diag.pipeline.STAGES`). It
needs no calibration and is causal, so the live monitor and the replay screen alike.

**Spikes** (electrical pick-up: one or two samples far off the signal) are kept out of the
diagnosers' updates. Per channel, over its *fresh* samples (a value that repeats the previous
one is a held sample of a slower acquisition and is passed as it is):

* the reference is the mean of the last ``REF_SAMPLES`` accepted fresh samples, the scale the
  running mean absolute deviation of the accepted samples from it (``SCALE_MEMORY`` samples;
  on white noise of sigma ``s`` it is ``0.89 s``);
* a sample farther than ``SPIKE_SCALES`` scales from the reference (about 8 sigmas; at least
  ``REL_FLOOR`` of the reference's magnitude, for nearly noise-free signals such as a derived
  mixture ratio) is a **candidate**: the diagnosers get NaN (a missing sample) in its place;
* the next fresh sample decides: back within the limit, the candidates were a **spike**
  (a data-quality event, counted at this sample); still beyond it on the same side, the
  signal really moved (a step): it is accepted and the reference restarts from it; after
  ``MAX_CANDIDATES`` candidates in a row, or a candidate repeated ``MAX_HELD`` times, the
  signal is taken as moved too.

Samples are screened in the armed window of the diagnosers only (``start_s`` to ``stop_s``,
as the sensor checks): ignition and shutdown move every signal faster than its noise, and
nothing is judged there; the reference and scale follow the signal all along.

On Gaussian noise a false candidate needs a 7-sigma deviation (about 1e-12 per sample); a
real step loses its first sample only (one sample period of delay, 1 ms at 1 kHz).

**Missing samples, lost blocks, time stamps, quantisation** are reported, not changed: NaN
samples per channel (a channel present in fewer than half the samples is "sparse": a slower
acquisition written as empty cells), gaps in the time base longer than 1.5 sample periods (a
lost block), the jitter of the time stamps and non-increasing ones, and the quantisation step of
channels whose fresh increments are whole multiples of one step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit

from workbench.record import DROPPED_TIME_STAMPS, TestRecord

__all__ = ["Screen", "DataQuality", "OK", "EXCLUDED", "SPIKE", "MISSING"]

#: Per-sample codes of a screened channel.
OK, EXCLUDED, SPIKE, MISSING = 0, 1, 2, 3
REF_SAMPLES = 4
SCALE_MEMORY = 64
SPIKE_SCALES = 9.0
MAX_CANDIDATES = 3
MAX_HELD = 64  # repeats of a candidate after which it is a level change (a held slow sample)
REL_FLOOR = 0.002
WARMUP_SAMPLES = 16  # fresh samples accepted before the screening starts
GAP_PERIODS = 1.5  # a time step longer than this many sample periods is a lost block
SPARSE_SHARE = 0.5  # a channel present in fewer samples is sparse, not missing

# per-channel state: ring of REF_SAMPLES accepted values, then these slots
_S_RING = 0
_S_N = REF_SAMPLES  # accepted fresh samples so far
_S_POS = REF_SAMPLES + 1  # next slot of the ring
_S_SCALE = REF_SAMPLES + 2
_S_LAST = REF_SAMPLES + 3  # last fresh raw value (NaN: none yet)
_S_CAND = REF_SAMPLES + 4  # last candidate's value
_S_NCAND = REF_SAMPLES + 5  # candidates in a row
_S_HELD = REF_SAMPLES + 6  # repeats of the last candidate
N_STATE = REF_SAMPLES + 7


@njit(cache=True, nogil=True)
def _accept(s: np.ndarray, x: float, reset: bool) -> None:
    """Take ``x`` into the reference (all of it on a level change)."""
    if reset:
        for k in range(REF_SAMPLES):
            s[_S_RING + k] = x
        s[_S_POS] = 0.0
        return
    s[_S_RING + int(s[_S_POS])] = x
    s[_S_POS] = (s[_S_POS] + 1.0) % REF_SAMPLES
    s[_S_N] += 1.0


@njit(cache=True, nogil=True)
def screen_run(
    state: np.ndarray,
    t: np.ndarray,
    x: np.ndarray,
    start_s: float,
    stop_s: float,
    codes: np.ndarray,
) -> int:
    """Screen the block ``x`` (channels x samples at times ``t`` [s]) from ``state``
    (channels x :data:`N_STATE`), judging in ``[start_s, stop_s)`` only; write each sample's
    code; return the number of samples excluded."""
    n_ch, n = x.shape
    excluded = 0
    for j in range(n_ch):
        s = state[j]
        for i in range(n):
            v = x[j, i]
            armed = start_s <= t[i] < stop_s
            if np.isnan(v):
                codes[j, i] = MISSING
                continue
            if v == s[_S_LAST]:  # a held sample: as the fresh one it repeats
                if s[_S_NCAND] > 0.0:
                    s[_S_HELD] += 1.0
                    if armed and s[_S_HELD] < MAX_HELD:
                        codes[j, i] = EXCLUDED
                        excluded += 1
                        continue
                    s[_S_NCAND] = 0.0  # it stays there: the signal moved
                    _accept(s, v, True)
                codes[j, i] = OK
                continue
            s[_S_LAST] = v
            s[_S_HELD] = 0.0
            n_acc = s[_S_N]
            if n_acc < REF_SAMPLES:
                _accept(s, v, False)
                codes[j, i] = OK
                continue
            m = 0.0
            for k in range(REF_SAMPLES):
                m += s[_S_RING + k]
            m /= REF_SAMPLES
            d = abs(v - m)
            if n_acc < WARMUP_SAMPLES:
                s[_S_SCALE] += (d - s[_S_SCALE]) / (n_acc - REF_SAMPLES + 1.0)
                _accept(s, v, False)
                codes[j, i] = OK
                continue
            lim = max(SPIKE_SCALES * s[_S_SCALE], REL_FLOOR * abs(m))
            if d <= lim:
                codes[j, i] = SPIKE if s[_S_NCAND] > 0.0 else OK
                s[_S_NCAND] = 0.0
                s[_S_SCALE] += (d - s[_S_SCALE]) / SCALE_MEMORY
                _accept(s, v, False)
            elif not armed or (
                s[_S_NCAND] > 0.0
                and (
                    (v - m) * (s[_S_CAND] - m) > 0.0  # still away on the same side: a step
                    or s[_S_NCAND] >= MAX_CANDIDATES
                )
            ):
                codes[j, i] = OK  # the signal moved: the reference restarts from here
                s[_S_NCAND] = 0.0
                _accept(s, v, True)
            else:
                codes[j, i] = EXCLUDED
                s[_S_CAND] = v
                s[_S_NCAND] += 1.0
                excluded += 1
    return excluded


@dataclass
class DataQuality:
    """What the screening found in one test (counts per channel; times in test time [s])."""

    #: channel -> spikes (confirmed), samples kept out of the diagnosers, NaN samples
    spikes: dict[str, int] = field(default_factory=dict)
    excluded: dict[str, int] = field(default_factory=dict)
    missing: dict[str, int] = field(default_factory=dict)
    #: channel -> share of the samples present, for channels present in fewer than half
    sparse: dict[str, float] = field(default_factory=dict)
    #: lost blocks: (start [s], length [s])
    gaps: list[tuple[float, float]] = field(default_factory=list)
    #: time stamps not after the previous one (the reader drops those samples)
    non_increasing: int = 0
    #: rms deviation of the time steps from the sample period, as a share of it
    jitter: float = 0.0
    #: the spike events: (test time [s], channel), in time order
    spike_times: list[tuple[float, str]] = field(default_factory=list)
    #: the test's samples, for the facts worked out only when asked (:attr:`quantised`)
    record: TestRecord | None = field(default=None, compare=False, repr=False)

    @cached_property
    def quantised(self) -> dict[str, float]:
        """Channel -> quantisation step [SI] of the channels whose increments are whole
        multiples of one step (worked out on first use: calibration's analyses never ask)."""
        out: dict[str, float] = {}
        if self.record is not None:
            for j, c in enumerate(self.record.channels):
                step = quantisation_step(self.record.data[j])
                if step is not None:
                    out[c] = step
        return out

    @property
    def n_events(self) -> int:
        """Data-quality events: spikes, NaN runs are counted as samples, lost blocks."""
        return sum(self.spikes.values()) + len(self.gaps) + self.non_increasing

    def lines(self) -> list[str]:
        """The report, one line per kind (empty: clean data)."""
        out = []
        if self.spikes:
            total = sum(self.spikes.values())
            worst = sorted(self.spikes.items(), key=lambda kv: (-kv[1], kv[0]))[:4]
            more = ", ..." if len(self.spikes) > 4 else ""
            each = ", ".join(f"{c} {k}" for c, k in worst)
            out.append(f"{total} spike{'s' * (total != 1)} kept out of the diagnosers "
                       f"({each}{more})")  # fmt: skip
        plain = {c: k for c, k in self.missing.items() if c not in self.sparse}
        if plain:
            total = sum(plain.values())
            out.append(f"{total} missing sample{'s' * (total != 1)} in {len(plain)} "
                       f"channel{'s' * (len(plain) != 1)}")  # fmt: skip
        if self.sparse:
            each = ", ".join(f"{c} {100 * v:.0f} %" for c, v in sorted(self.sparse.items())[:4])
            out.append(f"sparse channels (a slower acquisition?): {each}"
                       + (", ..." if len(self.sparse) > 4 else ""))  # fmt: skip
        for t0, length in self.gaps[:5]:
            out.append(f"lost block: {length:.3f} s of samples missing at {t0:.3f} s")
        if len(self.gaps) > 5:
            out.append(f"... {len(self.gaps) - 5} more lost blocks")
        if self.non_increasing:
            out.append(f"{self.non_increasing} sample(s) dropped: time stamp not after the "
                       "previous one")  # fmt: skip
        if self.jitter > 0.02:
            out.append(f"time stamps jitter by {100 * self.jitter:.1f} % of the sample period")
        if self.quantised:
            each = ", ".join(f"{c} {v:.3g}" for c, v in sorted(self.quantised.items())[:3])
            out.append(f"{len(self.quantised)} channel(s) quantised ({each}"
                       + (", ..." if len(self.quantised) > 3 else "") + ")")  # fmt: skip
        return out


class Screen:
    """The screening stage over a stream of blocks (state carried from block to block)."""

    def __init__(
        self,
        channels: Sequence[str],
        rate_hz: float,
        start_s: float = -math.inf,
        stop_s: float = math.inf,
    ) -> None:
        """``rate_hz``: the nominal sample rate (lost blocks); samples are judged in
        ``[start_s, stop_s)`` test time [s] only."""
        self.channels = tuple(channels)
        self.window = (float(start_s), float(stop_s))
        self.period_s = 1.0 / rate_hz if rate_hz > 0.0 else math.nan
        self._state = np.zeros((len(self.channels), N_STATE))
        self._state[:, _S_LAST] = np.nan
        self._t_last = math.nan
        self.quality = DataQuality()
        self._spikes = np.zeros(len(self.channels), np.int64)
        self._excluded = np.zeros(len(self.channels), np.int64)
        self._missing = np.zeros(len(self.channels), np.int64)
        self._n = 0

    def push(self, block: TestRecord) -> TestRecord:
        """The block as the diagnosers get it: its spike candidates NaN (the same record
        when there are none). Events and counts go to :attr:`quality`."""
        n = block.n_samples
        if n == 0:
            return block
        self._times(block.t)
        codes = np.empty((len(self.channels), n), np.int8)
        excluded = screen_run(self._state, block.t, block.data, *self.window, codes)
        q = self.quality
        spike = codes == SPIKE
        if spike.any():
            self._spikes += np.count_nonzero(spike, axis=1)
            for j, i in zip(*np.nonzero(spike), strict=True):
                q.spike_times.append((float(block.t[i]), self.channels[j]))
        self._missing += np.count_nonzero(codes == MISSING, axis=1)
        self._n += n
        if not excluded:
            return block
        out = codes == EXCLUDED
        self._excluded += np.count_nonzero(out, axis=1)
        data = block.data.copy()
        data[out] = np.nan
        return TestRecord(block.t, data, block.channels, block.meta)

    def _times(self, t: np.ndarray) -> None:
        prev = np.concatenate(([self._t_last], t[:-1]))
        dt = t - prev
        q = self.quality
        q.non_increasing += int(np.count_nonzero(dt <= 0.0))
        long = np.flatnonzero(dt > GAP_PERIODS * self.period_s)
        for i in long:
            q.gaps.append((float(prev[i]), float(dt[i] - self.period_s)))
        self._t_last = float(t[-1])

    def finish(self, record: TestRecord) -> DataQuality:
        """The counts, and the per-test facts over the whole ``record`` that need every
        sample (the jitter now; the quantisation when asked)."""
        q = self.quality
        q.spike_times.sort()
        q.non_increasing += int(record.meta.extra.get(DROPPED_TIME_STAMPS, 0) or 0)
        for j, c in enumerate(self.channels):
            if self._spikes[j]:
                q.spikes[c] = int(self._spikes[j])
            if self._excluded[j]:
                q.excluded[c] = int(self._excluded[j])
            if self._missing[j]:
                q.missing[c] = int(self._missing[j])
                present = 1.0 - self._missing[j] / max(self._n, 1)
                if present < SPARSE_SHARE:
                    q.sparse[c] = present
        t = record.t
        if t.size > 2 and math.isfinite(self.period_s):
            dt = np.diff(t)
            regular = dt[(dt > 0.0) & (dt <= GAP_PERIODS * self.period_s)]
            if regular.size:
                q.jitter = float(np.sqrt(np.mean((regular / self.period_s - 1.0) ** 2)))
        q.record = record
        return q


def quantisation_step(x: np.ndarray, most: int = 20_000) -> float | None:
    """The step of a quantised channel: the smallest fresh increment, when at least 99 % of
    the fresh increments are whole multiples of it and there are at least 100; else None.
    Judged on the middle ``most`` samples (a converter's step does not change in a test)."""
    if x.size > most:
        x = x[(x.size - most) // 2 :][:most]
    v = x[np.isfinite(x)]
    d = np.abs(np.diff(v))
    d = d[d > 0.0]
    if d.size < 100:
        return None
    step = float(np.min(d))
    k = d / step
    whole = np.abs(k - np.round(k)) <= 1e-3 * np.maximum(k, 1.0)
    if np.mean(whole) < 0.99 or np.median(k) > 1000.0:
        return None
    return step
