"""Effective channel rates from held samples, on simulated held exports and streams."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.info import describe
from workbench.rates import channel_rates, stream_rates_hz
from workbench.record import TestRecord
from workbench.sim import SimSpec, simulate
from workbench.sim.campaign import simulate_campaign
from workbench.sim.presets import preset_specs


def test_held_channels_are_detected_at_their_rate():
    spec = SimSpec(test_id="H", duration_s=2.0, rate_hz=500.0, ignition_s=1.0, seed=3,
                   profile="realistic-held")  # fmt: skip
    rec = simulate(spec).record
    rates = channel_rates(rec)
    assert rates["V2.T_out"].rate_hz == pytest.approx(100.0)
    assert rates["V2.T_out"].hold == 5 and rates["V2.T_out"].held
    assert rates["V2.P2"].rate_hz == pytest.approx(500.0) and not rates["V2.P2"].held
    fresh = rates["V2.Q"].fresh
    assert fresh.sum() == pytest.approx(rec.n_samples / 5, abs=1)
    assert np.array_equal(np.flatnonzero(fresh) % 5, np.zeros(fresh.sum(), dtype=int))


def test_fresh_value_equal_to_the_previous_one_stays_fresh_and_nan_is_not():
    t = np.arange(40) / 100.0
    y = np.repeat(np.arange(8, dtype=float), 5)
    y[10:15] = y[5]  # one acquisition repeats the previous value
    y[30:35] = np.nan
    rate = channel_rates(TestRecord(t, y[None, :], ["V2.T_out"]))["V2.T_out"]
    assert rate.hold == 5 and rate.rate_hz == pytest.approx(20.0)
    assert list(np.flatnonzero(rate.fresh)) == [0, 5, 10, 15, 20, 25, 35]


def test_stream_rates_use_each_time_base():
    t_fast, t_slow = np.arange(100) / 500.0, np.arange(20) / 100.0
    rng = np.random.default_rng(0)
    streams = {"a": (t_fast, rng.normal(size=100)), "b": (t_slow, rng.normal(size=20)),
               "c": (t_fast, np.repeat(rng.normal(size=20), 5))}  # fmt: skip
    rates = stream_rates_hz(streams)
    assert rates["a"] == pytest.approx(500.0)
    assert rates["b"] == pytest.approx(100.0)
    assert rates["c"] == pytest.approx(100.0)


def test_realistic_preset_and_info_rates(tmp_path):
    specs = preset_specs("campaign_2015_realistic", rate_hz=100.0)
    assert len(specs) == 22 and all(s.profile == "realistic" for s in specs)
    nominal = [s for s in specs if not s.faults]
    assert len(nominal) == 6 and sum(s.throttle is not None for s in nominal) == 1
    l3 = {(f.section, f.intensity, f.transient_s) for s in specs for f in s.faults
          if f.kind == "L3"}  # fmt: skip
    assert len(l3) == 12 and {sec for sec, *_ in l3} == {"V1", "V3"}
    one = SimSpec(test_id="H", duration_s=2.0, rate_hz=500.0, ignition_s=1.0, seed=1,
                  profile="realistic-held")  # fmt: skip
    simulate_campaign(tmp_path, "held", [one], "parquet")
    d = describe(tmp_path)
    assert d.rates_hz[0]["V1.T_wall"] == pytest.approx(100.0)
    assert d.rates_hz[0]["V1.P1"] == pytest.approx(500.0)


def test_held_test_in_tdms_is_natively_multirate_and_reads_back_held(tmp_path):
    from nptdms import TdmsFile

    from workbench.campaign import open_campaign
    from workbench.io import adapter_for
    from workbench.rates import stream_rates_hz

    spec = SimSpec(test_id="H", duration_s=2.0, rate_hz=500.0, ignition_s=1.0, seed=2,
                   profile="realistic-held")  # fmt: skip
    simulate_campaign(tmp_path, "held", [spec], "tdms")
    path = tmp_path / "H.tdms"
    groups = {g.name: len(g["t"]) for g in TdmsFile.read(path).groups()}
    assert groups == {"workbench": 1501, "rate_100Hz": 301}
    content = adapter_for(path).read(path)
    rates = stream_rates_hz(content.streams)
    assert rates["V2.T_out"] == pytest.approx(100.0) and rates["V2.P2"] == pytest.approx(500.0)
    back = open_campaign(tmp_path).load("H")
    held = simulate(spec).record
    assert np.array_equal(back.select(held.channels).data, held.data, equal_nan=True)
