"""Damaged TDMS, Parquet and MCAP files, and channel names a format cannot hold."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from inputs_helpers import assert_refused, small_record  # noqa: E402

from workbench.io import write_test_file  # noqa: E402
from workbench.record import TestRecord  # noqa: E402


@pytest.mark.parametrize("fmt", ["tdms", "parquet", "mcap"])
@pytest.mark.parametrize("keep", [0.0, 0.5, 0.97])
def test_an_empty_or_truncated_file_is_one_line(tmp_path: Path, fmt: str, keep: float) -> None:
    path = write_test_file(small_record(), tmp_path / f"T01.{fmt}")
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    line = assert_refused(tmp_path, ["info", path], f"T01.{fmt}")
    assert any(w in line for w in ("empty", "truncated", "corrupt")), line


def test_a_truncated_tdms_does_not_print_npTDMS_messages(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from workbench.cli.main import app

    path = write_test_file(small_record(), tmp_path / "T01.tdms")
    path.write_bytes(path.read_bytes()[:-40])
    result = CliRunner().invoke(app, ["info", str(path)])
    assert result.exit_code == 2
    assert "nptdms" not in result.output.lower() + result.stderr.lower()


def test_tdms_wf_increment_as_a_string_is_one_line(tmp_path: Path) -> None:
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    path = tmp_path / "bench.tdms"
    with TdmsWriter(str(path)) as w:
        props = {"wf_increment": "0.001", "wf_start_offset": 0.0}
        w.write_segment([RootObject(), GroupObject("g"),
                         ChannelObject("g", "V2.P1", np.ones(10), properties=props)])  # fmt: skip
    assert_refused(tmp_path, ["info", path], "wf_increment", "expected a number")


def test_tdms_without_numeric_channels_is_one_line(tmp_path: Path) -> None:
    from nptdms import GroupObject, RootObject, TdmsWriter

    path = tmp_path / "bench.tdms"
    with TdmsWriter(str(path)) as w:
        w.write_segment([RootObject(properties={"x": 1}), GroupObject("g")])
    assert_refused(tmp_path, ["info", path], "no numeric channel")


def test_parquet_with_non_utf8_metadata_is_one_line(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    path = write_test_file(small_record(), tmp_path / "T01.parquet")
    table = pq.read_table(path)
    meta = dict(table.schema.metadata)
    meta[b"workbench.campaign"] = b"\xff\xfe\x00bad"
    pq.write_table(table.replace_schema_metadata(meta), path)
    assert_refused(tmp_path, ["info", path], "not UTF-8")


def test_parquet_with_only_a_time_column_is_one_line(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = tmp_path / "T01.parquet"
    pq.write_table(pa.table({"t": np.arange(5.0)}), path)
    assert_refused(tmp_path, ["info", path], "no channel")


def test_mcap_record_with_no_channels_is_one_line(tmp_path: Path) -> None:
    empty = TestRecord(np.arange(5.0), np.empty((0, 5)), ())
    path = write_test_file(empty, tmp_path / "T01.mcap")
    for command in (["info", path], ["replay", path, "-o", tmp_path / "x.rrd"]):
        assert_refused(tmp_path, command, "T01.mcap")


@pytest.mark.parametrize(
    ("name", "fmt"),
    [("a,b", "csv"), ("a\nb", "csv"), ("a\nb", "parquet"), ("t", "csv"), ("t", "parquet"),
     ("t", "tdms"), ("time", "tdms"), (" V2.Q", "mcap"), ("V2.P1 [bar]", "csv")],
)  # fmt: skip
def test_convert_refuses_a_channel_name_the_output_cannot_hold(
    tmp_path: Path, name: str, fmt: str
) -> None:
    record = small_record()
    odd = TestRecord(record.t, record.data[:2], ("V2.P1", name), record.meta)
    src = write_test_file(odd, tmp_path / "odd.mcap")
    line = assert_refused(tmp_path, ["convert", src, tmp_path / f"out.{fmt}"], f"out.{fmt}")
    assert "channel name" in line, line


@pytest.mark.parametrize("fmt", ["mcap", "parquet", "csv", "tdms"])
def test_what_convert_writes_info_reads(tmp_path: Path, fmt: str) -> None:
    from typer.testing import CliRunner

    from workbench.cli.main import app

    src = write_test_file(small_record(), tmp_path / "T01.mcap")
    out = tmp_path / f"T01_out.{fmt}"
    assert CliRunner().invoke(app, ["convert", str(src), str(out)]).exit_code == 0
    result = CliRunner().invoke(app, ["info", str(out)])
    assert result.exit_code == 0, result.output
    assert "V2.P2" in result.output


def test_a_csv_with_only_a_time_column_is_one_line_in_info_and_replay(tmp_path: Path) -> None:
    path = tmp_path / "only_t.csv"
    path.write_text("t\n0\n0.01\n0.02\n")
    for command in (["info", path], ["replay", path, "-o", tmp_path / "x.rrd"]):
        assert_refused(tmp_path, command, "only_t.csv", "no channel")
