"""``workbench info`` / ``workbench convert`` through typer's CliRunner, including bad input.

Every bad input gives one line ``workbench: error: <path>: <problem>`` and exit code 2.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from io_helpers import WRITTEN_FORMATS, make_record, quantised
from typer.testing import CliRunner

from workbench.campaign import CampaignInfo, TestEntry, open_campaign, write_campaign_toml
from workbench.cli.main import app
from workbench.io import read_test_file, write_test_file
from workbench.record import TestRecord

runner = CliRunner()


def run(*args: str | Path) -> tuple[int, str, str]:
    result = runner.invoke(app, [str(a) for a in args])
    return result.exit_code, result.stdout, result.stderr


def assert_bad_input(args: tuple[str | Path, ...], path: Path, *fragments: str) -> str:
    code, out, err = run(*args)
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    assert lines[0].startswith(f"workbench: error: {path}: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert "Traceback" not in out + err
    return lines[0]


def small_campaign(folder: Path, fmt: str = "mcap") -> tuple[TestRecord, TestRecord]:
    folder.mkdir(exist_ok=True)
    a = make_record(n_samples=1200, seed=1)
    b = make_record(n_samples=900, seed=2).with_meta(test_id="T08", nominal=True, faults=())
    write_test_file(a, folder / f"T07.{fmt}")
    write_test_file(b, folder / f"T08.{fmt}")
    info = CampaignInfo(
        name="unit_campaign",
        tests=(
            TestEntry.from_meta(a.meta, f"T07.{fmt}"),
            TestEntry.from_meta(b.meta, f"T08.{fmt}"),
        ),
    )
    write_campaign_toml(info, folder / "campaign.toml")
    return a, b


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --- info ----------------------------------------------------------------------------------


def test_info_on_a_campaign_lists_tests_channels_and_truth(tmp: Path) -> None:
    small_campaign(tmp / "c")
    code, out, err = run("info", tmp / "c")
    assert code == 0, err
    assert "campaign unit_campaign" in out and "2 tests" in out
    assert "T07" in out and "T08" in out and "T07.mcap" in out
    assert "L3 V2 at 0.500 s" in out  # ground truth, in test time
    assert "V2.T_wall" in out and "g/s" in out and "°C" in out and "1000" in out  # display units


def test_info_on_one_file_shows_ranges_and_missing(tmp: Path) -> None:
    rec = make_record(n_samples=1000)
    path = write_test_file(rec, tmp / "T07.parquet")
    code, out, err = run("info", path)
    assert code == 0, err
    assert "test T07" in out and "1000 samples" in out and "duration 0.999 s" in out
    row = next(line for line in out.splitlines() if "M.P1 " in line)
    lo_bar = np.nanmin(quantised(rec)[0]) / 1e5  # shown in bar (display units)
    assert f"{lo_bar:.3f}" in row and "bar" in row and "0.30" in row  # 3 of 1000 missing


def test_info_on_a_file_in_a_campaign_uses_the_campaign(tmp: Path) -> None:
    small_campaign(tmp / "c", fmt="csv")  # CSV carries no metadata: it comes from the campaign
    code, out, err = run("info", tmp / "c" / "T07.csv")
    assert code == 0, err
    assert "campaign: unit_campaign" in out and "L3 V2 at 0.500 s" in out


# --- bad input: one line, exit 2 -----------------------------------------------------------


def test_missing_file(tmp: Path) -> None:
    assert_bad_input(("info", tmp / "T99.mcap"), tmp / "T99.mcap", "no such file")


def test_unknown_extension(tmp: Path) -> None:
    path = tmp / "T01.xlsx"
    path.write_bytes(b"PK")
    assert_bad_input(("info", path), path, "unknown file extension '.xlsx'")


def test_truncated_mcap(record: TestRecord, tmp: Path) -> None:
    path = write_test_file(record, tmp / "T07.mcap")
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert_bad_input(("info", path), path, "truncated or corrupt MCAP file")


def test_corrupt_mcap(tmp: Path) -> None:
    path = tmp / "T07.mcap"
    path.write_bytes(b"this is not an mcap file at all" * 10)
    assert_bad_input(("info", path), path, "truncated or corrupt MCAP file")


def test_mcap_with_damaged_sample_block(record: TestRecord, tmp: Path) -> None:
    from mcap.writer import Writer

    from workbench.io.mcap_schema import SCHEMA_NAME, file_descriptor_set

    path = tmp / "T07.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(SCHEMA_NAME, "protobuf", file_descriptor_set())
        cid = w.register_channel("/workbench/samples", "protobuf", sid)
        w.add_message(cid, log_time=0, data=b"\x0a\xff\xff\x03\x00", publish_time=0)
        w.finish()
    assert_bad_input(("info", path), path, "corrupt MCAP sample block")


def test_truncated_parquet(record: TestRecord, tmp: Path) -> None:
    path = write_test_file(record, tmp / "T07.parquet")
    path.write_bytes(path.read_bytes()[:-100])
    assert_bad_input(("info", path), path, "truncated or corrupt Parquet file")


def test_corrupt_csv(tmp: Path) -> None:
    path = tmp / "T07.csv"
    path.write_text("t,V2.P1\n0.0,1.0\n0.001,abc\n")
    assert_bad_input(("info", path), path, "truncated or corrupt CSV file")


def test_truncated_csv(record: TestRecord, tmp: Path) -> None:
    path = write_test_file(record, tmp / "T07.csv")
    text = path.read_text()
    path.write_text(text[: len(text) // 2 - 7])  # cut inside a row
    assert_bad_input(("info", path), path, "truncated or corrupt CSV file")


def test_required_channel_missing(record: TestRecord, tmp: Path) -> None:
    path = write_test_file(record.select(["V2.P1", "V2.Q"]), tmp / "T07.mcap")
    assert_bad_input(("info", path, "--require", "V2.P2"), path, "required channel 'V2.P2' missing")


@pytest.mark.parametrize(
    ("times", "word"), [("0.0,0.001,0.001", "duplicate"), ("0.0,0.002,0.001", "decreasing")]
)
def test_bad_timestamps(times: str, word: str, tmp: Path) -> None:
    path = tmp / "T01.csv"
    path.write_text("t,V2.P1\n" + "".join(f"{t},1.0\n" for t in times.split(",")))
    line = assert_bad_input(("info", path), path, f"{word} timestamps", "sample 2")
    assert "'V2.P1'" in line


def test_unknown_unit_in_csv_header(tmp: Path) -> None:
    path = tmp / "T01.csv"
    path.write_text("t,V2.P1 [barz]\n0.0,1.0\n0.001,1.0\n")
    assert_bad_input(("info", path), path, "unknown unit 'barz'", "'V2.P1'")
    path.write_text("t,V2.P1 [furlong]\n0.0,1.0\n0.001,1.0\n")  # pint knows it: a length
    assert_bad_input(("info", path), path, "'furlong' is not a unit of 'Pa'", "pressure")


def test_unknown_unit_in_campaign_toml(tmp: Path) -> None:
    small_campaign(tmp / "c")
    toml = tmp / "c" / "campaign.toml"
    toml.write_text(
        toml.read_text().replace("[[test]]", '[units]\n"V2.P1" = "barz"\n\n[[test]]', 1)
    )
    assert_bad_input(("info", tmp / "c"), toml, "unknown unit 'barz'", "'V2.P1'")


def test_wrong_kind_of_unit(tmp: Path) -> None:
    path = tmp / "T01.csv"
    path.write_text("t,V2.T_out [bar]\n0.0,1.0\n0.001,1.0\n")
    assert_bad_input(("info", path), path, "'bar' is not a unit of 'K'")


def test_unknown_key_in_campaign_toml(tmp: Path) -> None:
    small_campaign(tmp / "c")
    toml = tmp / "c" / "campaign.toml"
    toml.write_text(toml.read_text().replace("ignition_s = 2.0", "ignition_s = 2.0\ncolour = 1", 1))
    assert_bad_input(("info", tmp / "c"), toml, "test[0]", "unknown key 'colour'")


def test_mistyped_key_in_campaign_toml(tmp: Path) -> None:
    small_campaign(tmp / "c")
    toml = tmp / "c" / "campaign.toml"
    toml.write_text(toml.read_text().replace("ignition_s", "ignition_sec", 1))
    assert_bad_input(
        ("info", tmp / "c"), toml, "unknown key 'ignition_sec'", "did you mean 'ignition_s'"
    )


def test_wrongly_typed_value_in_campaign_toml(tmp: Path) -> None:
    small_campaign(tmp / "c")
    toml = tmp / "c" / "campaign.toml"
    toml.write_text(toml.read_text().replace("ignition_s = 2.0", 'ignition_s = "2 s"', 1))
    assert_bad_input(("info", tmp / "c"), toml, "test[0].ignition_s", "expected a number")


def test_folder_without_campaign_toml(tmp: Path) -> None:
    assert_bad_input(("info", tmp), tmp, "not a campaign folder")


# --- convert -------------------------------------------------------------------------------


@pytest.mark.parametrize("src_fmt", WRITTEN_FORMATS + ("tdms",))
@pytest.mark.parametrize("dst_fmt", WRITTEN_FORMATS + ("tdms",))
def test_convert_between_formats(src_fmt: str, dst_fmt: str, record: TestRecord, tmp: Path) -> None:
    src = write_test_file(record, tmp / f"in.{src_fmt}")
    dst = tmp / f"out.{dst_fmt}"
    before = sha(src)
    code, out, err = run("convert", src, dst)
    assert code == 0, err
    assert sha(src) == before  # the input is never modified
    back = read_test_file(dst, meta=record.meta if "csv" in (src_fmt, dst_fmt) else None)
    assert back.channels == record.channels
    assert np.array_equal(back.data, quantised(record), equal_nan=True)
    assert np.array_equal(back.t, read_test_file(src, meta=back.meta).t)
    if "csv" not in (src_fmt, dst_fmt):
        assert back.meta == record.meta


def test_convert_refuses_to_overwrite_without_force(record: TestRecord, tmp: Path) -> None:
    src = write_test_file(record, tmp / "in.mcap")
    dst = tmp / "out.parquet"
    dst.write_bytes(b"precious")
    assert_bad_input(("convert", src, dst), dst, "already exists", "--force")
    assert dst.read_bytes() == b"precious"
    code, _, err = run("convert", src, dst, "--force")
    assert code == 0, err
    assert read_test_file(dst).channels == record.channels


def test_failed_convert_leaves_no_partial_file(record: TestRecord, tmp: Path) -> None:
    src = write_test_file(record, tmp / "in.mcap")
    src.write_bytes(src.read_bytes()[:-200])
    before = sha(src)
    assert_bad_input(("convert", src, tmp / "out.parquet"), src, "truncated or corrupt")
    assert sorted(p.name for p in tmp.iterdir()) == ["in.mcap"]  # no output, no temporary
    assert sha(src) == before


def test_write_failure_midway_leaves_no_partial_file(tmp: Path) -> None:
    rec = make_record(n_samples=50).with_meta(extra={"not json": object()})
    with pytest.raises(ValueError, match="JSON"):
        write_test_file(rec, tmp / "out.mcap")
    assert list(tmp.iterdir()) == []


def test_convert_unknown_output_extension(record: TestRecord, tmp: Path) -> None:
    src = write_test_file(record, tmp / "in.mcap")
    assert_bad_input(("convert", src, tmp / "out.h5"), tmp / "out.h5", "unknown file extension")


def test_convert_campaign_folder(tmp: Path) -> None:
    a, b = small_campaign(tmp / "c", fmt="csv")
    before = {p.name: sha(p) for p in (tmp / "c").iterdir()}
    code, out, err = run("convert", tmp / "c", tmp / "c_mcap", "--to", "mcap")
    assert code == 0, err
    assert {p.name: sha(p) for p in (tmp / "c").iterdir()} == before
    converted = open_campaign(tmp / "c_mcap")
    assert [e.file for e in converted.entries] == ["T07.mcap", "T08.mcap"]
    for rec in (a, b):
        back = converted.load(rec.meta.test_id)
        assert np.array_equal(back.data, quantised(rec), equal_nan=True)
        assert back.meta.faults == rec.meta.faults
    assert sorted(p.name for p in tmp.iterdir()) == ["c", "c_mcap"]
    assert (tmp / "c_mcap").stat().st_mode & 0o777 == (tmp / "c").stat().st_mode & 0o777
    assert_bad_input(("convert", tmp / "c", tmp / "c_mcap"), tmp / "c_mcap", "already exists")


def test_corrupt_tdms(tmp: Path) -> None:
    path = tmp / "R1.tdms"
    path.write_bytes(b"TDSm" + b"\x00" * 40)
    assert_bad_input(("info", path), path, "truncated or corrupt TDMS file")


def test_parquet_without_time_column(tmp: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = tmp / "T1.parquet"
    pq.write_table(pa.table({"V2.P1": [1.0, 2.0]}), path)
    assert_bad_input(("info", path), path, "no time column 't'")


def test_csv_without_a_time_column(tmp: Path) -> None:
    path = tmp / "T1.csv"
    path.write_text("V2.P1,V2.P2\n1,0\n2,1\n")
    assert_bad_input(("info", path), path, "no time column", "'V2.P1'", "time_column")
    path.write_text("V2.P1,t\n1,0\n2,1\n")  # the time column need not come first
    assert np.array_equal(read_test_file(path)["V2.P1"], [1.0, 2.0])


def test_empty_csv(tmp: Path) -> None:
    path = tmp / "T1.csv"
    path.write_text("")
    assert_bad_input(("info", path), path, "empty CSV file")


def test_info_never_modifies_its_inputs(tmp: Path) -> None:
    small_campaign(tmp / "c")
    before = {p.name: (sha(p), p.stat().st_mtime_ns) for p in (tmp / "c").iterdir()}
    assert run("info", tmp / "c")[0] == 0
    assert run("info", tmp / "c" / "T07.mcap")[0] == 0
    assert {p.name: (sha(p), p.stat().st_mtime_ns) for p in (tmp / "c").iterdir()} == before


def test_fault_descriptions() -> None:
    from workbench.io.summary import describe_fault
    from workbench.record import Fault

    assert describe_fault(Fault("L3", "V2", 16.0, 0.01, 0.5)) == (
        "L3 V2 at 16.000 s, quick (0.01 s), intensity 0.5"
    )
    assert describe_fault(Fault("L2", "V2", 35.0, 2.0, 0.3)).startswith("L2 V2 at 35.000 s, slow")
    assert describe_fault(Fault("drift", "V3", 30.0, 0.0, 0.05, channel="V3.T_out")) == (
        "drift V3.T_out at 30.000 s, intensity 0.05"
    )


def test_written_files_get_the_usual_permissions(record: TestRecord, tmp: Path) -> None:
    import os

    mask = os.umask(0o022)
    os.umask(mask)
    for fmt in WRITTEN_FORMATS:
        path = write_test_file(record, tmp / f"p.{fmt}")
        assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600


def test_convert_campaign_with_tags_and_units_gives_si_files(tmp: Path) -> None:
    src = tmp / "bench"
    src.mkdir()
    (src / "R1.csv").write_text("t,PT-V2-01\n0,45\n0.001,46\n0.002,47\n")
    (src / "campaign.toml").write_text(
        '[campaign]\nname = "bench"\n\n[tags]\n"PT-V2-01" = "V2.P1"\n\n[units]\n"V2.P1" = "bar"\n'
        '\n[[test]]\nid = "R1"\nfile = "R1.csv"\nignition_s = 0.001\n'
    )
    code, _, err = run("convert", src, tmp / "si", "--to", "parquet")
    assert code == 0, err
    converted = open_campaign(tmp / "si")
    assert dict(converted.info.tags) == {} and dict(converted.info.units) == {}
    original, back = open_campaign(src).load("R1"), converted.load("R1")
    assert back.channels == ("V2.P1",) and np.allclose(back["V2.P1"], [45e5, 46e5, 47e5])
    assert back.equals(original)
