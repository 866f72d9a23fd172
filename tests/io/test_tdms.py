"""TDMS: LabVIEW-style exports (waveform properties, tags, units, two rates) and our writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from io_helpers import quantised
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

from workbench.campaign import load_test
from workbench.io import read_test_file, write_test_file
from workbench.record import TestRecord


def _bench_export(path: Path) -> None:
    """A LabVIEW-like export: bench tags, bar and degC, 1 kHz pressures and 100 Hz temperatures."""
    n_fast, n_slow = 1000, 100
    p1_bar = 45.0 + 0.01 * np.arange(n_fast)
    t_degc = 20.0 + 0.1 * np.arange(n_slow)
    fast = {"wf_increment": 0.001, "wf_start_offset": 0.0, "unit_string": "bar"}
    slow = {"wf_increment": 0.01, "wf_start_offset": 0.0, "unit_string": "degC"}
    with TdmsWriter(str(path)) as w:
        w.write_segment(
            [
                RootObject(properties={"operator": "bench"}),
                GroupObject("Pressures"),
                ChannelObject("Pressures", "PT-V2-01", p1_bar, properties=fast),
                GroupObject("Temperatures"),
                ChannelObject("Temperatures", "TT-V2-02", t_degc, properties=slow),
            ]
        )


def test_bench_export_with_campaign_tags_units_and_two_rates(tmp: Path) -> None:
    _bench_export(tmp / "R01.tdms")
    (tmp / "campaign.toml").write_text(
        '[campaign]\nname = "bench_2014"\n\n'
        '[tags]\n"PT-V2-01" = "V2.P1"\n"TT-V2-02" = "V2.T_out"\n\n'
        '[[test]]\nid = "R01"\nfile = "R01.tdms"\nignition_s = 0.2\n'
    )
    rec = load_test(tmp / "R01.tdms")
    assert rec.channels == ("V2.P1", "V2.T_out")
    assert rec.n_samples == 1000 and rec.meta.test_id == "R01"
    assert np.isclose(rec.t[0], -0.2) and np.isclose(rec.sample_rate_hz, 1000.0)
    assert np.allclose(rec["V2.P1"][:3], [45.00e5, 45.01e5, 45.02e5])
    # the 100 Hz temperature is held (zero-order) onto the 1 kHz base, in kelvin
    assert np.allclose(rec["V2.T_out"][:10], 293.15)
    assert np.allclose(rec["V2.T_out"][10:20], 293.25)
    assert np.allclose(rec["V2.T_out"][-1], 293.15 + 9.9)


def test_unmapped_export_reads_under_its_own_tags(tmp: Path) -> None:
    _bench_export(tmp / "R02.tdms")
    rec = read_test_file(tmp / "R02.tdms")
    assert rec.channels == ("PT-V2-01", "TT-V2-02")
    assert rec.meta.test_id == "R02"


def test_written_tdms_reads_back_bit_exact(record: TestRecord, tmp: Path) -> None:
    back = read_test_file(write_test_file(record, tmp / "T07.tdms"))
    assert back.channels == record.channels
    assert np.array_equal(back.data, quantised(record), equal_nan=True)
    assert np.array_equal(back.t, read_test_file(write_test_file(record, tmp / "x.mcap")).t)
    assert back.meta == record.meta


def test_written_tdms_carries_labview_waveform_properties(record: TestRecord, tmp: Path) -> None:
    from nptdms import TdmsFile

    f = TdmsFile.read(write_test_file(record, tmp / "T07.tdms"))
    ch = f["workbench"]["V2.P1"]
    assert ch.properties["unit_string"] == "Pa"
    assert np.isclose(ch.properties["wf_increment"], 1.0e-3)
    assert np.allclose(ch.time_track(), record.file_time)


def test_datetime_time_channels_count_from_the_earliest_stamp(tmp: Path) -> None:
    start = np.datetime64("2014-06-12T10:00:00.000000")
    fast = start + np.arange(100) * np.timedelta64(10, "ms")
    slow = start + np.timedelta64(500, "ms") + np.arange(10) * np.timedelta64(100, "ms")
    with TdmsWriter(str(tmp / "R3.tdms")) as w:
        w.write_segment(
            [
                ChannelObject("Fast", "Time", fast),
                ChannelObject("Fast", "PT-V2-01", np.arange(100.0)),
                ChannelObject("Slow", "Time", slow),
                ChannelObject("Slow", "TT-V2-02", 300.0 + np.arange(10.0)),
            ]
        )
    rec = read_test_file(tmp / "R3.tdms")
    assert np.allclose(rec.t, np.arange(100) * 0.01)
    assert np.isnan(rec["TT-V2-02"][:50]).all()  # the slow group starts 0.5 s later
    assert rec["TT-V2-02"][50] == 300.0 and rec["TT-V2-02"][60] == 301.0
