"""The screening stage: spikes kept out of the models, data-quality events counted apart."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.diag.screen import EXCLUDED, Screen, quantisation_step
from workbench.diag.sensor.spike import SPIKING_COUNT, spiking
from workbench.record import TestRecord

RATE = 1000.0


def _record(x: np.ndarray, t: np.ndarray | None = None) -> TestRecord:
    x = np.atleast_2d(x)
    t = np.arange(x.shape[1]) / RATE if t is None else t
    names = tuple(f"V{j + 1}.P2" if j < 3 else "T.P2" for j in range(x.shape[0]))
    return TestRecord(t, x, names[: x.shape[0]])


def _screen(rec: TestRecord, block: int | None = None) -> tuple[np.ndarray, Screen]:
    s = Screen(rec.channels, RATE, 0.1, np.inf)
    n = rec.n_samples
    step = block or n
    parts = [s.push(TestRecord(rec.t[i : i + step], rec.data[:, i : i + step], rec.channels))
             for i in range(0, n, step)]  # fmt: skip
    s.finish(rec)
    return np.concatenate([p.data for p in parts], axis=1), s


def test_spikes_are_kept_out_and_counted_without_false_ones() -> None:
    rng = np.random.default_rng(1)
    x = 30e5 + 5e3 * rng.standard_normal((3, 20_000))
    hits = [(0, 5000), (0, 12000), (1, 7000), (2, 15000)]
    for j, i in hits:
        x[j, i] += 10 * 5e3 * (1 if i % 2 else -1)
    clean, s = _screen(_record(x))
    q = s.quality
    assert sum(q.spikes.values()) == len(hits)
    assert sorted(np.argwhere(np.isnan(clean)).tolist()) == sorted([list(h) for h in hits])
    assert [round(t * RATE) for t, _ in q.spike_times] == sorted(i + 1 for _, i in hits)
    assert q.lines()[0].startswith("4 spikes kept out of the diagnosers")


def test_a_step_is_a_step_and_loses_one_sample() -> None:
    rng = np.random.default_rng(2)
    x = 30e5 + 5e3 * rng.standard_normal(4000)
    x[2000:] -= 3e5  # a leak's quick drop, 60 sigmas
    clean, s = _screen(_record(x))
    assert np.flatnonzero(np.isnan(clean[0])).tolist() == [2000]
    assert s.quality.spikes == {}
    assert np.array_equal(clean[0, 2001:], x[2001:])


def test_held_samples_of_a_slower_acquisition_pass_untouched() -> None:
    rng = np.random.default_rng(3)
    slow = 300.0 + 0.3 * rng.standard_normal(400)
    x = np.repeat(slow, 10)  # 100 Hz held in a 1 kHz file
    clean, s = _screen(_record(x))
    assert np.array_equal(clean[0], x)
    assert s.quality.excluded == {}


@pytest.mark.parametrize("block", [1, 7, 500])
def test_streaming_equals_batch(block: int) -> None:
    rng = np.random.default_rng(4)
    x = 30e5 + 5e3 * rng.standard_normal((2, 3000))
    x[0, [500, 1700]] += 6e4
    x[1, 2000:] += 1e5
    rec = _record(x)
    whole, s1 = _screen(rec)
    parts, s2 = _screen(rec, block)
    assert np.array_equal(np.isnan(whole), np.isnan(parts))
    assert s1.quality == s2.quality


def test_lost_blocks_jitter_and_quantisation_are_reported() -> None:
    t = np.arange(3000) / RATE
    t = np.delete(t, np.s_[1000:1120])  # 120 ms lost
    rng = np.random.default_rng(5)
    x = np.round((30e5 + 5e3 * rng.standard_normal(t.size)) / 1e3) * 1e3  # 0.01 bar steps
    _, s = _screen(_record(x, t))
    q = s.quality
    assert len(q.gaps) == 1 and q.gaps[0][0] == pytest.approx(0.999)
    assert q.gaps[0][1] == pytest.approx(0.120, abs=1e-9)
    assert q.quantised == {"V1.P2": pytest.approx(1e3)}
    assert q.jitter == pytest.approx(0.0, abs=1e-9)
    assert any(line.startswith("lost block: 0.120 s") for line in q.lines())
    assert quantisation_step(rng.standard_normal(1000)) is None


def test_only_a_channel_that_keeps_spiking_is_a_sensor_fault() -> None:
    t = np.arange(10_000) / RATE
    flags = np.zeros(t.size, bool)
    flags[::500] = True  # one spike every 0.5 s: pick-up, never an alarm
    assert not spiking(flags, t).any()
    burst = flags.copy()
    burst[6001 : 6001 + 150 * SPIKING_COUNT : 150] = True  # ten more within 1.5 s
    alarm = spiking(burst, t)
    idx = np.flatnonzero(burst)
    within = [np.count_nonzero((t[idx] > t[i] - 2.0) & (idx <= i)) for i in range(t.size)]
    expected = [i for i, k in enumerate(within) if k >= SPIKING_COUNT]
    assert alarm.any() and np.flatnonzero(alarm).tolist() == expected


def test_the_pipeline_keeps_spikes_out_of_the_filters(sim_nominal, sim_settings) -> None:  # type: ignore[no-untyped-def]
    from workbench.diag.pipeline import Pipeline
    from workbench.diag.sensor import calibrate_sensors

    rec = sim_nominal[2]
    data = rec.data.copy()
    rng = np.random.default_rng(6)
    rows = [rec.channels.index(c) for c in ("V2.T_out", "V2.P1", "M.Q", "chamber.Pc")]
    hits = rng.integers(8000, rec.n_samples - 3000, size=(len(rows), 40))
    for r, idx in zip(rows, hits, strict=True):
        data[r, idx] += 12.0 * np.nanstd(np.diff(rec.data[r, 8000:9000])) / np.sqrt(2.0)
    spiky = TestRecord(rec.t, data, rec.channels, rec.meta)
    pipeline = Pipeline(sim_settings, calibrate_sensors(sim_nominal[:2], sim_settings))
    clean, noisy = pipeline.analyse(rec), pipeline.analyse(spiky)
    assert not any(tr.flag.any() for tr in clean.diagnosers)
    assert not any(tr.flag.any() for tr in noisy.diagnosers), "a spike moved a filter"
    assert sum(noisy.quality.spikes.values()) >= 0.9 * hits.size
    assert not noisy.verdict.spans
    from workbench.evaluate.check import score_run

    run = score_run(noisy.traces, noisy.verdict, (), True, noisy.quality.lines())
    assert run.alarms == () and run.quality[0].endswith(")")
    assert EXCLUDED == 1
