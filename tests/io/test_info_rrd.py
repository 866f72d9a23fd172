"""``workbench info`` on a replay ``.rrd`` (recordings, tests, settings, provenance) and on
several paths at once."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
from io_helpers import make_record
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.io import write_test_file
from workbench.replay.describe import describe_rrd
from workbench.replay.properties import log_campaign, log_provenance, log_settings, log_test

runner = CliRunner()


def write_rrd(path: Path) -> None:
    record = make_record(n_samples=50, rate_hz=100.0).with_meta(test_id="F7", campaign="c2014")
    rec = rr.RecordingStream("mascotte_workbench", recording_id="c2014")
    log_campaign(rec, {"name": "c2014", "tests": 1})
    log_test(rec, record, file="F7.mcap")
    log_settings(rec, "A", "calibrated on N1", "0123abcd", "x = 1")
    log_provenance(rec, {"A": "0123abcd"})
    rec.set_time("test_time", duration=0.0)
    rec.log("/meas/V2/P1", rr.Scalars(np.array([1.0])))
    rec.save(str(path))


def test_describe_rrd(tmp_path: Path) -> None:
    write_rrd(tmp_path / "r.rrd")
    d = describe_rrd(tmp_path / "r.rrd")
    assert d.recordings == (("mascotte_workbench", "c2014"),)
    assert d.properties["campaign"]["name"] == "c2014"
    assert "F7" in d.tests and d.tests["F7"]["file"] == "F7.mcap"
    assert d.settings["A"] == {"source": "calibrated on N1", "hash": "0123abcd"}
    assert d.properties["provenance"]["settings_hash_A"] == "0123abcd"


def test_info_on_several_paths(tmp_path: Path) -> None:
    write_rrd(tmp_path / "r.rrd")
    record = make_record(n_samples=20, rate_hz=100.0).with_meta(test_id="T3")
    write_test_file(record, tmp_path / "T3.parquet")
    r = runner.invoke(app, ["info", str(tmp_path / "r.rrd"), str(tmp_path / "T3.parquet")])
    assert r.exit_code == 0, r.output
    assert "recording" in r.output and "c2014" in r.output and "F7" in r.output
    assert "settings A: calibrated on N1 (hash 0123abcd)" in r.output
    assert "test T3 in" in r.output


def test_damaged_rrd_is_one_line(tmp_path: Path) -> None:
    write_rrd(tmp_path / "r.rrd")
    data = (tmp_path / "r.rrd").read_bytes()
    for name, content in (("empty", b""), ("cut", data[: len(data) // 2]), ("junk", b"junk\n")):
        path = tmp_path / f"{name}.rrd"
        path.write_bytes(content)
        r = runner.invoke(app, ["info", str(tmp_path / "r.rrd"), str(path)])
        assert r.exit_code == 2, (name, r.output)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"workbench: error: {path}: "), r.stderr
        assert ".rrd file" in lines[0]
