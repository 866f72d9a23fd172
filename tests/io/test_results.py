"""``diagnose --out``: Parquet (units as field metadata), CSV (units in the header) and MCAP
(per-sample layout), measurements and diagnoser outputs together."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.diag.results import column_unit, result_columns, write_results
from workbench.record import TestMeta, TestRecord


def tables_and_record() -> tuple[list[dict[str, np.ndarray]], TestRecord]:
    t = np.arange(50) * 0.01 - 0.1
    record = TestRecord(
        t, np.vstack([1e5 + t, 288.0 + t]), ("V2.P1", "V2.T_in"), TestMeta(test_id="T1")
    )
    cols = {
        "test": np.full(t.size, "T1", dtype=object),
        "t": t,
        "KF-P/V2.estimate": 2e5 + t,
        "KF-P/V2.residual": t,
        "KF-P/V2.flag": t > 0.2,
        "redline/V2.trip.P1": np.zeros(t.size, dtype=bool),
    }
    return [cols], record


@pytest.mark.parametrize("ext", ["parquet", "csv", "mcap"])
def test_result_formats(tmp_path: Path, ext: str) -> None:
    tables, record = tables_and_record()
    merged = result_columns(tables, lambda test: record)
    path = write_results(
        tmp_path / f"r.{ext}", merged, settings_text="x = 1\n", settings_hash="abc"
    )
    if ext == "parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema}
        assert units["V2.P1"] == "Pa" and units["KF-P/V2.estimate"] == "Pa"
        assert units["KF-P/V2.flag"] == "1" and units["t"] == "s"
        assert np.array_equal(table.column("V2.T_in").to_numpy(), record["V2.T_in"])
        assert table.schema.metadata[b"workbench.settings_hash"] == b"abc"
    elif ext == "csv":
        import pandas as pd

        frame = pd.read_csv(path)
        assert list(frame.columns[:4]) == ["test", "t [s]", "V2.P1 [Pa]", "V2.T_in [K]"]
        assert "KF-P/V2.residual [Pa]" in frame.columns
        assert np.array_equal(frame["KF-P/V2.flag [1]"].to_numpy(), tables[0]["KF-P/V2.flag"])
    else:
        from mcap.reader import make_reader
        from mcap_protobuf.decoder import DecoderFactory

        seen = []
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages():
                assert channel.topic == "/T1/V2"
                fields = json.loads(channel.metadata["fields"])
                assert fields["P1"] == "V2.P1" and fields["KF_P_estimate"] == "KF-P/V2.estimate"
                assert json.loads(channel.metadata["units"])["KF-P/V2.estimate"] == "Pa"
                seen.append((msg.t_s, msg.P1, msg.KF_P_estimate, msg.KF_P_flag))
        got = np.array(seen)
        assert np.array_equal(got[:, 0], record.t)
        assert np.array_equal(got[:, 1], record["V2.P1"].astype(np.float32))
        assert np.array_equal(got[:, 3], tables[0]["KF-P/V2.flag"].astype(np.float32))


def test_units_of_result_columns() -> None:
    units = {"KF-T": "K", "PI": "kg/s"}
    assert column_unit("KF-T/V2.variance", units) == "K^2"
    assert column_unit("KF-T/V2.s1", units) == "1"
    assert column_unit("V2.Q", units) == "kg/s"
    assert column_unit("redline/V2.trip.P1", units) == "1"


def test_diagnose_out_unknown_extension_is_one_line(tmp_path: Path) -> None:
    r = CliRunner().invoke(app, ["diagnose", str(tmp_path), "--out", str(tmp_path / "x.xlsx")])
    assert r.exit_code == 2 and "unknown result format '.xlsx'" in r.stderr
