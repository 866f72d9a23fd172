"""Acquisition artefacts and operating conditions (workbench.sim.artefacts): each does what it
says, reproducibly from the seed, without changing the other draws, and every file format
writes and reads it back."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from workbench.channels import ALL_CHANNELS
from workbench.errors import WorkbenchError
from workbench.io import read_test_file, write_test_file
from workbench.record import Fault, TestRecord
from workbench.sim import SimSpec, simulate
from workbench.sim.artefacts import (
    ARTEFACTS,
    MISSING_CHANNEL,
    QUANTISATION_STEPS,
    delayed,
    parse_artefacts,
)
from workbench.sim.simulator import supply_pressure_pa

RATE_HZ = 200.0
BASE = SimSpec(test_id="A", duration_s=3.0, rate_hz=RATE_HZ, ignition_s=1.0, seed=4)
TEMPS = [c for c in ALL_CHANNELS if c.split(".")[1] in ("T_in", "T_out", "T_wall")]


def _run(*names: str, **changes):
    return simulate(replace(BASE, artefacts=names, **changes))


@pytest.fixture(scope="module")
def clean():
    return _run()


@pytest.fixture(scope="module")
def spiked():
    return _run("spikes")


def _dq(result):
    return result.record.meta.extra["data_quality"]


def test_no_artefact_is_the_plain_simulation(clean):
    plain = simulate(BASE)
    assert clean.record.equals(plain.record)
    assert "artefacts" not in plain.record.meta.extra


def test_unknown_or_conflicting_artefacts_are_refused():
    with pytest.raises(WorkbenchError, match="unknown artefact 'spike'"):
        parse_artefacts("spike")
    with pytest.raises(WorkbenchError, match="choose one inlet"):
        parse_artefacts("cold-inlet,inlet-range")
    assert parse_artefacts(" spikes, skew ") == ("spikes", "skew")
    with pytest.raises(WorkbenchError):
        simulate(replace(BASE, artefacts=("bogus",)))


def test_spikes_are_ten_sigma_at_the_recorded_times_and_nothing_else_moves(clean, spiked):
    diff = spiked.record.data - clean.record.data
    times = _dq(spiked)["spikes"]
    n = sum(len(v) for v in times.values())
    expected = clean.record.data.size / 2000  # about 14
    assert 3 <= n <= 4 * expected
    for k, name in enumerate(ALL_CHANNELS):
        hit = np.flatnonzero(diff[k] != 0)
        assert np.allclose(spiked.record.t[hit], times.get(name, []))
        if hit.size:
            sizes = np.abs(diff[k, hit])
            assert np.allclose(sizes, sizes[0], rtol=1e-6)  # 10 sigma of the channel
    p = ALL_CHANNELS.index("V2.P1")
    big = np.abs(diff[p][diff[p] != 0])
    assert big.size == 0 or np.allclose(big, 10 * 0.05e5, rtol=1e-6)
    assert spiked.record.meta.nominal is True and spiked.record.meta.extra["artefacts"] == [
        "spikes"
    ]


def test_an_added_artefact_leaves_the_other_draws(spiked):
    both = _run("spikes", "nan")
    assert _dq(both)["spikes"] == _dq(spiked)["spikes"]
    ok = np.isfinite(both.record.data)
    assert np.array_equal(both.record.data[ok], spiked.record.data[ok])


def test_determinism_from_the_seed():
    names = ("spikes", "nan", "lost-block", "jitter", "inlet-range")
    a, b = _run(*names), _run(*names)
    assert a.record.equals(b.record) and _dq(a) == _dq(b)
    c = _run(*names, seed=5)
    assert _dq(c) != _dq(a)


def test_skew_delays_the_temperatures_by_40_ms(clean):
    skewed = _run("skew")
    m = round(0.040 * RATE_HZ)  # 8 samples
    for name in ALL_CHANNELS:
        x, y = clean.record[name], skewed.record[name]
        if name in TEMPS:
            assert np.array_equal(y[m:], x[:-m])
        else:
            assert np.array_equal(x, y)
    # measured by cross-correlation on a wall temperature during the ignition transient
    x, y = clean.record["V2.T_wall"], skewed.record["V2.T_wall"]
    lags = range(0, 20)
    err = [np.sum((y[20 + k :] - x[20 : x.size - k]) ** 2) for k in lags]
    assert int(np.argmin(err)) == m
    assert np.allclose(delayed(np.arange(6.0), 2.5), [0, 0, 0, 0.5, 1.5, 2.5])


def test_nan_samples_where_the_truth_says(clean):
    r = _run("nan")
    runs = _dq(r)["nan"]
    assert runs and any(m >= 2 for v in runs.values() for _, m in v)
    for k, name in enumerate(ALL_CHANNELS):
        lost = np.flatnonzero(np.isnan(r.record.data[k]) & ~np.isnan(clean.record.data[k]))
        want = []
        for t0, m in runs.get(name, []):
            i0 = int(np.argmin(np.abs(r.record.t - t0)))
            want += list(range(i0, i0 + m))
        assert lost.tolist() == want


def test_lost_block_is_a_gap_in_time_of_50_to_200_ms(clean):
    r = _run("lost-block")
    ((before, after, m),) = _dq(r)["lost_blocks"]
    assert 0.05 * RATE_HZ - 1 <= m <= 0.2 * RATE_HZ + 1
    assert r.record.n_samples == clean.record.n_samples - m
    dt = np.diff(r.record.t)
    assert np.isclose(dt.max(), (m + 1) / RATE_HZ) and np.isclose(after - before, dt.max())
    assert r.truth.n_samples == clean.record.n_samples  # the truth keeps the regular base


def test_jitter_keeps_time_increasing_within_a_tenth_of_the_period(clean):
    r = _run("jitter")
    shift = r.record.t - clean.record.t
    assert np.all(np.diff(r.record.t) > 0)
    assert np.abs(shift).max() <= 0.1 / RATE_HZ + 1e-12 and np.abs(shift).max() > 0.05 / RATE_HZ
    assert np.array_equal(r.record.data, clean.record.data)


def test_quantisation_steps(clean):
    r = _run("quantisation")
    p = r.record["V2.P1"] / QUANTISATION_STEPS["pressure"]
    t = r.record["V2.T_out"] / QUANTISATION_STEPS["temperature"]
    assert np.allclose(p, np.round(p), atol=1e-6) and np.allclose(t, np.round(t), atol=1e-6)
    assert np.abs(r.record["V2.P1"] - clean.record["V2.P1"]).max() <= 500.0 + 1e-6


def test_missing_channel_and_slow_temperatures(clean):
    r = _run("missing-channel", "slow-temperatures")
    assert MISSING_CHANNEL not in r.record.channels and len(r.record.channels) == 35
    y = r.record["V2.T_out"]
    assert np.all(np.isfinite(y[::2])) and np.all(np.isnan(y[1::2]))
    assert np.all(np.isfinite(r.record["V2.P1"]))
    assert _dq(r)["slow_rates_hz"]["V2.T_out"] == 100.0


def test_blowdown_falls_8_bar_over_the_firing_and_the_flows_follow(clean):
    spec = replace(BASE, artefacts=("blowdown",))
    r = simulate(spec)
    ps = supply_pressure_pa(spec)
    k_ign = round(BASE.ignition_s * RATE_HZ)
    k_shut = round((BASE.ignition_s + BASE.duration_s - 1.0) * RATE_HZ)
    assert np.isclose(ps[k_ign] - ps[k_shut], 8e5)
    assert np.isclose(supply_pressure_pa(BASE)[k_shut], 60e5)
    assert r.truth["V2.P1"][-1] < clean.truth["V2.P1"][-1] - 2e5
    assert r.truth["V2.Q"][-1] < clean.truth["V2.Q"][-1]


def test_inlet_water_temperatures():
    for names, lo, hi in ((("cold-inlet",), 275.0, 275.0), (("warm-inlet",), 300.0, 300.0),
                          (("inlet-range",), 275.0, 300.0)):  # fmt: skip
        r = _run(*names)
        t_in = r.truth["V2.T_in"]
        assert lo - 1e-9 <= t_in.min() and t_in.max() <= hi + 1e-9
        assert np.isclose(_dq(r)["water_in_k"], t_in[0], atol=1e-3)


def test_two_burns_are_visible_in_the_chamber_pressure():
    r = _run("two-burn")
    (a0, a1), (b0, b1) = _dq(r)["burns_s"]
    assert (a0, a1, b0, b1) == (0.0, 2.0, 7.0, 9.0)
    t, pc = r.truth.t, r.truth["chamber.Pc"]
    assert np.isclose(t[-1], 10.0)
    burning = pc > 10e5
    edges = np.flatnonzero(np.diff(burning.astype(int)))
    assert edges.size == 4  # ignition, shutdown, re-ignition, shutdown
    assert pc[np.searchsorted(t, 5.0)] < 2e5 and pc[np.searchsorted(t, 8.0)] > 25e5


def test_long_firing_is_240_s():
    r = simulate(replace(BASE, rate_hz=10.0, max_step_s=2e-3, artefacts=("long",), noise=False))
    assert np.isclose(r.record.t[-1], 240.0) and r.spec.duration_s == BASE.duration_s


def test_faults_and_truth_survive_the_artefacts():
    fault = Fault("L3", "V2", 1.5, 0.01, 0.3)
    r = _run("spikes", "lost-block", faults=(fault,))
    assert r.record.meta.faults == (fault,) and r.record.meta.nominal is False


ALL_RECORD = ("skew", "slow-temperatures", "spikes", "quantisation", "nan", "missing-channel",
              "lost-block", "jitter")  # fmt: skip


@pytest.mark.parametrize("ext", ["mcap", "tdms", "csv", "parquet", "mf4"])
def test_every_format_writes_and_reads_the_artefacts_back(tmp_path, ext):
    rec = _run(*ALL_RECORD).record
    back = read_test_file(write_test_file(rec, tmp_path / f"A.{ext}"), meta=rec.meta)
    assert back.channels == rec.channels
    assert np.allclose(back.t, rec.t, atol=1e-9)
    assert np.array_equal(np.isnan(back.data), np.isnan(rec.data))
    assert np.allclose(back.data, rec.data, rtol=1e-6, equal_nan=True)
    if ext != "csv":  # CSV has no embedded metadata (campaign.toml carries it)
        embedded = read_test_file(tmp_path / f"A.{ext}").meta.extra
        assert embedded["artefacts"] == list(ALL_RECORD)
        assert embedded["data_quality"]["missing"] == [MISSING_CHANNEL]


@pytest.mark.parametrize("ext", ["mcap", "tdms", "csv", "parquet", "mf4"])
def test_a_repeated_time_stamp_is_dropped_by_every_reader_and_reported(tmp_path, ext):
    from workbench.record import DROPPED_TIME_STAMPS

    rec = _run("repeated-time").record
    path = write_test_file(rec, tmp_path / f"R.{ext}")
    back = read_test_file(path, meta=rec.meta)
    assert np.all(np.diff(back.t) > 0.0)
    assert back.n_samples == rec.n_samples - 1
    assert back.meta.extra[DROPPED_TIME_STAMPS] == 1


def test_a_time_base_that_keeps_going_back_is_refused(tmp_path):
    rec = _run().record
    t = rec.t.copy()
    t[100:200:2] = t[99]  # 50 repeats in 2000 samples: more than 1 %
    bad = TestRecord(t, rec.data, rec.channels, rec.meta)
    path = write_test_file(bad, tmp_path / "B.mcap")
    with pytest.raises(WorkbenchError, match=r"duplicate timestamps .* more than 1%"):
        read_test_file(path)


def test_every_artefact_is_known_and_documented():
    from workbench.sim import artefacts

    for name in ARTEFACTS:
        assert f"``{name}``" in (artefacts.__doc__ or "")


def test_simulate_command_writes_the_artefacts_into_the_campaign(tmp_path):
    from typer.testing import CliRunner

    from workbench.campaign import open_campaign
    from workbench.cli.main import app

    runner = CliRunner()
    out = tmp_path / "camp"
    args = ["simulate", str(out), "--duration", "3", "--rate", "100", "--profile",
            "bench-like", "--artefacts", "spikes,missing-channel,lost-block"]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "artefacts: spikes, missing-channel, lost-block" in res.output
    camp = open_campaign(out)
    assert camp.entries[0].description == "artefacts: spikes, missing-channel, lost-block"
    assert MISSING_CHANNEL not in camp.load("T01").channels
    rec = read_test_file(out / "T01.mcap")  # the file's embedded metadata, as the profile's
    assert rec.meta.extra["profile"] == "bench-like"
    assert rec.meta.extra["artefacts"] == ["spikes", "missing-channel", "lost-block"]
    bad = runner.invoke(app, ["simulate", str(tmp_path / "x"), "--artefacts", "spike"])
    assert bad.exit_code == 2 and "unknown artefact 'spike'" in bad.output
