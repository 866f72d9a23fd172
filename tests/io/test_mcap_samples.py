"""The per-sample MCAP layout: standard protobuf decoders and ``rerun mcap convert`` see one
time-stamped message per sample with one named float field per channel."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from io_helpers import make_record

from workbench.errors import WorkbenchError
from workbench.io import read_test_file, write_layout, write_test_file
from workbench.record import TestRecord


@pytest.fixture(scope="module")
def record() -> TestRecord:
    return make_record(n_samples=300, rate_hz=100.0, ignition_s=1.0).select(
        ["V2.P1", "V2.P2", "V2.T_in", "chamber.Pc"]
    )


def test_per_sample_layout_round_trips(record: TestRecord, tmp_path: Path) -> None:
    path = write_test_file(record, tmp_path / "s.mcap", layout="samples")
    back = read_test_file(path)
    assert back.channels == record.channels and back.meta == record.meta
    assert np.array_equal(back.t, record.t)
    assert np.array_equal(
        back.data, record.data.astype(np.float32).astype(np.float64), equal_nan=True
    )
    with write_layout("samples"):  # what `simulate --layout samples` does for its writers
        again = write_test_file(record, tmp_path / "s2.mcap")
    assert again.read_bytes() == path.read_bytes()
    with pytest.raises(WorkbenchError, match="no layout 'rows'"):
        write_test_file(record, tmp_path / "x.mcap", layout="rows")


def test_standard_protobuf_decoder_sees_one_message_per_sample(
    record: TestRecord, tmp_path: Path
) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path = write_test_file(record, tmp_path / "s.mcap", layout="samples")
    got: dict[str, list[tuple[int, float, float]]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema is not None and schema.name.startswith("workbench.samples.")
            first = "P1" if channel.topic == "/workbench/V2" else "Pc"
            got.setdefault(channel.topic, []).append(
                (message.log_time, decoded.t_s, getattr(decoded, first))
            )
    assert sorted(got) == ["/workbench/V2", "/workbench/chamber"]
    v2 = np.array(got["/workbench/V2"])
    assert v2.shape == (record.n_samples, 3)
    assert np.array_equal(v2[:, 1], record.file_time)
    assert np.array_equal(v2[:, 2].astype(np.float32), record["V2.P1"].astype(np.float32))
    assert np.all(np.diff(v2[:, 0]) > 0)  # log_time per sample


@pytest.mark.skipif(shutil.which("rerun") is None, reason="rerun CLI not installed")
def test_rerun_mcap_convert_gives_time_series(record: TestRecord, tmp_path: Path) -> None:
    import pyarrow.compute as pc
    import rerun.chunk as ch

    path = write_test_file(record, tmp_path / "s.mcap", layout="samples")
    rrd = tmp_path / "s.rrd"
    done = subprocess.run(
        ["rerun", "mcap", "convert", str(path), "-o", str(rrd)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    rows: dict[str, list[float]] = {}
    times: list[int] = []
    for chunk in ch.RrdReader(rrd).stream().to_chunks():
        batch = chunk.to_record_batch()
        column = "workbench.samples.V2:message"
        if column not in batch.schema.names:
            continue
        flat = pc.list_flatten(batch.column(column))
        for field in ("t_s", "P1", "P2", "T_in"):
            rows.setdefault(field, []).extend(pc.struct_field(flat, field).to_pylist())
        times.extend(batch.column("message_log_time").cast("int64").to_pylist())
    # one row per sample on the log-time timeline, one named float series per channel
    order = np.argsort(times)
    assert len(times) == record.n_samples
    assert np.array_equal(np.array(rows["t_s"])[order], record.file_time)
    for field, channel in (("P1", "V2.P1"), ("P2", "V2.P2"), ("T_in", "V2.T_in")):
        got = np.array(rows[field], dtype=np.float32)[order]
        assert np.array_equal(got, record[channel].astype(np.float32), equal_nan=True), field
