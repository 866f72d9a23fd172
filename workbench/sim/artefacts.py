"""Acquisition artefacts and operating conditions of a real bench, applied to a simulated test.

An artefact set is chosen on :attr:`workbench.sim.SimSpec.artefacts` (``workbench simulate
--artefacts spikes,skew``), on top of any profile. With none, the simulator's outputs are what
they were, bit for bit. Every artefact draws from its own random stream, ``[seed, 19,
crc32(name)]``, so adding one changes none of the other draws. Magnitudes after issue 19.

**Inputs of the simulation** (the physics follows through the model):

* ``blowdown``: the water supply tank blows down: its pressure falls 8 bar between ignition and
  the (last) shutdown, at the same slope from water on to the end (the kernel's supply drift,
  added to a realistic profile's own);
* ``inlet-range``: inlet water temperature uniform in 275-300 K (``cold-inlet``: 275 K,
  ``warm-inlet``: 300 K), with the water density of that temperature;
* ``long``: a 240 s firing (the spec's duration replaced);
* ``two-burn``: two burns in one file: the spec's burn (shutdown 1 s before its end), a pause,
  re-ignition :data:`REIGNITION_S` after the first burn's end, and a second burn as long as the
  first. The record then covers ``2 D + 4 s`` of test time.

**Post-processing of the record** (in this order; the truth and internal records of
:class:`~workbench.sim.SimResult` keep the full, regular time base):

* ``skew``: the temperature channels (``T_in``, ``T_out``, ``T_wall``) are acquired by a system
  whose clock runs 40 ms late: the value written at ``t`` is the one at ``t - 40 ms`` (linear
  interpolation between samples when 40 ms is not a whole number of samples);
* ``slow-temperatures``: the temperatures acquired at a lower rate (every ``m``-th sample,
  ``m = max(2, round(rate / 100 Hz))``), the cells between written empty (NaN), not held;
* ``spikes``: electrical pick-up: each sample of each channel with a noise sigma is a spike
  with probability 1/2000, of ``+-10`` sigma of that channel's noise (one sample);
* ``quantisation``: every channel rounded to its ADC step (:data:`QUANTISATION_STEPS`: a
  14-16 bit converter over each transducer's span, rounded: pressure 0.01 bar, temperature
  0.05 K, branch flow 1 g/s, feed flow 0.1 g/s, mixture ratio 0.001);
* ``nan``: isolated NaN samples (1 in 5000) and 1-3 runs of 2-10 samples in about a third of
  the channels (at least one);
* ``missing-channel``: :data:`MISSING_CHANNEL` absent from the file;
* ``lost-block``: one acquisition block of 50-200 ms lost on every channel in the firing's
  steady part: the samples are absent from the time base (a gap in time; every format writes a
  gap, none needs equal rows);
* ``jitter``: each time stamp moved by up to +-10 % of the sample period (uniform; still
  strictly increasing);
* ``repeated-time``: one time stamp in the firing repeated (the sample after it carries the
  same time). The workbench's readers refuse such a file as bad input.

The data-quality truth goes into ``meta.extra["data_quality"]`` (test time [s], after the time
stamps are final): ``spikes`` channel -> times; ``nan`` channel -> ``[first time, samples]``
runs; ``lost_blocks`` ``[last time before, first time after, samples lost]``; ``missing``
channels; ``skew_s`` channel -> skew; ``slow_rates_hz`` channel -> rate; ``repeated_s``;
``jitter_s`` (the largest shift); and for the inputs ``supply_blowdown_bar``, ``water_in_k``,
``burns_s`` (``[ignition, shutdown start]`` per burn). ``meta.extra["artefacts"]`` lists the
artefacts applied. A nominal test with artefacts stays nominal.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.sim.params import BAR
from workbench.sim.sensors import delayed, signal_kind

__all__ = [
    "ARTEFACTS",
    "INPUT_ARTEFACTS",
    "RECORD_ARTEFACTS",
    "ISSUE_19",
    "QUANTISATION_STEPS",
    "MISSING_CHANNEL",
    "REIGNITION_S",
    "ArtefactInputs",
    "check_artefacts",
    "parse_artefacts",
    "artefact_inputs",
    "apply_record_artefacts",
    "delayed",  # of workbench.sim.sensors, the skew's delay
]

#: Artefacts that change the simulation's inputs.
INPUT_ARTEFACTS: tuple[str, ...] = (
    "blowdown", "inlet-range", "cold-inlet", "warm-inlet", "long", "two-burn",
)  # fmt: skip
#: Artefacts applied to the sensor record, in the order they are applied.
RECORD_ARTEFACTS: tuple[str, ...] = (
    "skew", "slow-temperatures", "spikes", "quantisation", "nan", "missing-channel",
    "lost-block", "jitter", "repeated-time",
)  # fmt: skip
#: Every artefact, in display order.
ARTEFACTS: tuple[str, ...] = (*RECORD_ARTEFACTS, *INPUT_ARTEFACTS)
#: The artefacts of issue 19's goals (``repeated-time`` and the fixed inlet ends left out).
ISSUE_19: tuple[str, ...] = (
    "quantisation", "spikes", "nan", "skew", "lost-block", "jitter", "blowdown",
    "inlet-range", "long", "two-burn", "missing-channel", "slow-temperatures",
)  # fmt: skip
_INLETS = {"cold-inlet": 275.0, "warm-inlet": 300.0}

#: ADC step per signal kind (:func:`~workbench.sim.sensors.signal_kind`) [SI] (module docstring).
QUANTISATION_STEPS: Mapping[str, float] = {
    "pressure": 0.01 * BAR, "temperature": 0.05, "branch_flow": 1.0e-3, "feed_flow": 1.0e-4,
    "MR": 1.0e-3,
}  # fmt: skip
SPIKE_RATE = 1.0 / 2000.0  # spikes per sample and channel
SPIKE_SIGMAS = 10.0  # spike size [noise sigmas]
NAN_RATE = 1.0 / 5000.0  # isolated NaN samples per sample (in the channels that have them)
SKEW_S = 0.040  # lag of the temperature acquisition's clock [s]
SLOW_RATE_HZ = 100.0  # acquisition rate of slow-temperatures [Hz]
LOST_BLOCK_S = (0.05, 0.20)  # length of the lost block [s]
JITTER_PERIODS = 0.10  # largest time-stamp shift [sample periods]
BLOWDOWN_PA = 8.0 * BAR  # supply pressure fall between ignition and the last shutdown [Pa]
INLET_RANGE_K = (275.0, 300.0)
LONG_S = 240.0  # firing of ``long`` [s after ignition]
#: re-ignition of ``two-burn``, after the end of the first burn's test time [s]
REIGNITION_S = 4.0
#: The channel ``missing-channel`` removes (issue 19: no wall thermocouple on one branch).
MISSING_CHANNEL = "V2.T_wall"
_TEMPERATURES = ("T_in", "T_out", "T_wall")


def check_artefacts(names: Iterable[str]) -> tuple[str, ...]:
    """``names`` as a tuple if every one is known and none repeats (at most one inlet), else a
    :class:`WorkbenchError` listing the known ones."""
    out = tuple(names)
    for n in out:
        if n not in ARTEFACTS:
            raise WorkbenchError(None, f"unknown artefact {n!r} (known: {', '.join(ARTEFACTS)})")
    if len(set(out)) != len(out):
        raise WorkbenchError(None, f"artefacts {', '.join(out)}: one is given twice")
    inlets = [n for n in out if n in ("inlet-range", *_INLETS)]
    if len(inlets) > 1:
        raise WorkbenchError(None, f"artefacts {', '.join(inlets)}: choose one inlet temperature")
    return out


def parse_artefacts(text: str) -> tuple[str, ...]:
    """``"spikes,skew"`` -> ``("spikes", "skew")`` (checked; empty text: none)."""
    return check_artefacts(p.strip() for p in text.split(",") if p.strip())


def _rng(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng([seed, 19, zlib.crc32(name.encode())])


@dataclass(frozen=True)
class ArtefactInputs:
    """What the input artefacts change: the test time after ignition [s], the burns
    ``(ignition, shutdown start)`` in test time [s] (one burn: empty, the simulator's own
    sequence), the supply pressure fall between ignition and the last shutdown [Pa] and the
    inlet water temperature [K] (None: the profile's)."""

    duration_s: float
    burns_s: tuple[tuple[float, float], ...] = ()
    blowdown_pa: float = 0.0
    water_in_k: float | None = None

    def truth(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.blowdown_pa:
            out["supply_blowdown_bar"] = self.blowdown_pa / BAR
        if self.water_in_k is not None:
            out["water_in_k"] = round(self.water_in_k, 3)
        if self.burns_s:
            out["burns_s"] = [list(b) for b in self.burns_s]
        return out


def artefact_inputs(
    names: Iterable[str], duration_s: float, seed: int, shutdown_before_end_s: float
) -> ArtefactInputs:
    """The input artefacts of ``names`` for a test of ``duration_s`` [s after ignition]."""
    names = tuple(names)
    d = LONG_S if "long" in names else duration_s
    burns: tuple[tuple[float, float], ...] = ()
    if "two-burn" in names:
        second = d + REIGNITION_S
        burns = ((0.0, d - shutdown_before_end_s), (second, second + d - shutdown_before_end_s))
        d = second + d
    t_in = None
    if "inlet-range" in names:
        t_in = float(_rng(seed, "inlet-range").uniform(*INLET_RANGE_K))
    for n, k in _INLETS.items():
        if n in names:
            t_in = k
    return ArtefactInputs(d, burns, BLOWDOWN_PA if "blowdown" in names else 0.0, t_in)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first index, length) of each run of True."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(a), int(b - a)) for a, b in zip(starts, stops, strict=True)]


def _steady_index(t: np.ndarray, margin_s: float = 3.0) -> tuple[int, int]:
    """Index range of the firing's steady part (test time ``margin_s`` to the end minus it)."""
    lo = int(np.searchsorted(t, min(margin_s, 0.3 * t[-1])))
    hi = int(np.searchsorted(t, t[-1] - min(margin_s, 0.3 * t[-1])))
    return lo, max(hi, lo + 1)


def apply_record_artefacts(
    t_s: np.ndarray,
    data: np.ndarray,
    channels: tuple[str, ...],
    names: Iterable[str],
    *,
    seed: int,
    rate_hz: float,
    sigma: Mapping[str, float],
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], dict[str, Any]]:
    """The record artefacts of ``names`` applied to samples ``data`` (channels x samples, at
    test times ``t_s`` on the regular base of ``rate_hz``); ``sigma`` is each channel's noise
    1 sigma [SI]. Returns ``(t, data, channels, data-quality truth)`` (copies)."""
    names = set(names)
    t = np.array(t_s, dtype=np.float64)
    out = np.array(data, dtype=np.float64)
    n = t.size
    temps = [i for i, c in enumerate(channels) if c.split(".", 1)[1] in _TEMPERATURES]
    spikes = np.zeros(out.shape, bool)
    nans = np.zeros(out.shape, bool)
    dq: dict[str, Any] = {}
    if "skew" in names:
        for i in temps:
            out[i] = delayed(out[i], SKEW_S * rate_hz)
        dq["skew_s"] = {channels[i]: SKEW_S for i in temps}
    if "slow-temperatures" in names:
        m = max(2, round(rate_hz / SLOW_RATE_HZ))
        for i in temps:
            out[i, np.arange(n) % m != 0] = np.nan
        dq["slow_rates_hz"] = {channels[i]: rate_hz / m for i in temps}
    if "spikes" in names:
        rng = _rng(seed, "spikes")
        for i, c in enumerate(channels):
            hit = rng.random(n) < SPIKE_RATE
            signs = np.where(rng.random(n) < 0.5, -1.0, 1.0)
            s = sigma.get(c, 0.0)
            hit &= np.isfinite(out[i]) & (s > 0)
            out[i, hit] += SPIKE_SIGMAS * s * signs[hit]
            spikes[i] = hit
    if "quantisation" in names:
        steps = {}
        for i, c in enumerate(channels):
            step = QUANTISATION_STEPS.get(signal_kind(c))
            if step is not None:
                out[i] = step * np.round(out[i] / step)
                steps[c] = step
        dq["quantisation"] = steps
    if "nan" in names:
        rng = _rng(seed, "nan")
        chosen = rng.random(len(channels)) < 1.0 / 3.0
        chosen[int(rng.integers(len(channels)))] = True
        for i in map(int, np.flatnonzero(chosen)):
            mask = rng.random(n) < NAN_RATE
            for _ in range(int(rng.integers(1, 4))):
                length = int(rng.integers(2, 11))
                k0 = int(rng.integers(0, max(1, n - length)))
                mask[k0 : k0 + length] = True
            nans[i] = mask & np.isfinite(out[i])
            out[i, mask] = np.nan
    keep_ch = list(range(len(channels)))
    if "missing-channel" in names and MISSING_CHANNEL in channels:
        keep_ch.remove(channels.index(MISSING_CHANNEL))
        dq["missing"] = [MISSING_CHANNEL]
    kept = np.arange(n)
    lost: list[tuple[int, int]] = []
    if "lost-block" in names:
        rng = _rng(seed, "lost-block")
        length = max(1, round(float(rng.uniform(*LOST_BLOCK_S)) * rate_hz))
        lo, hi = _steady_index(t)
        k0 = int(rng.integers(lo, max(lo + 1, hi - length)))
        k0 = min(max(k0, 1), max(1, n - length - 1))
        kept = np.concatenate((kept[:k0], kept[k0 + length :]))
        lost.append((k0, length))
    if "jitter" in names:
        rng = _rng(seed, "jitter")
        t = t + rng.uniform(-JITTER_PERIODS, JITTER_PERIODS, n) / rate_hz
        dq["jitter_s"] = JITTER_PERIODS / rate_hz
    if "repeated-time" in names:
        lo, hi = _steady_index(t)
        k = int(_rng(seed, "repeated-time").integers(lo, hi))
        t[k] = t[k - 1]
        dq["repeated_s"] = [round(float(t[k]), 6)]
    t_out = t[kept]
    data_out = out[np.ix_(np.asarray(keep_ch, dtype=np.intp), kept)]
    names_out = tuple(channels[i] for i in keep_ch)
    if lost:
        dq["lost_blocks"] = [[round(float(t[k0 - 1]), 6), round(float(t[k0 + m]), 6), m]
                             for k0, m in lost]  # fmt: skip
    if "spikes" in names:
        dq["spikes"] = {names_out[j]: [round(float(x), 6) for x in t_out[spikes[i, kept]]]
                        for j, i in enumerate(keep_ch) if spikes[i, kept].any()}  # fmt: skip
    if "nan" in names:
        dq["nan"] = {names_out[j]: [[round(float(t_out[a]), 6), m]
                                    for a, m in _runs(nans[i, kept])]
                     for j, i in enumerate(keep_ch) if nans[i, kept].any()}  # fmt: skip
    return t_out, data_out, names_out, dq
