"""``workbench simulate`` through typer's CliRunner: campaign folder, ground truth, bad input."""

from __future__ import annotations

import re
from dataclasses import replace

import pytest
from typer.testing import CliRunner

from workbench.campaign import open_campaign
from workbench.cli.main import app
from workbench.errors import WorkbenchError
from workbench.record import Fault, OperatingPoint
from workbench.sim import SimSpec, simulate, simulate_campaign
from workbench.sim.failures import parse_fault_spec

runner = CliRunner()


def test_simulate_writes_a_campaign_with_ground_truth(tmp_path):
    out = tmp_path / "camp"
    res = runner.invoke(
        app,
        [
            "simulate",
            str(out),
            "--tests",
            "2",
            "--duration",
            "6",
            "--rate",
            "200",
            "--seed",
            "5",
            "--fault",
            "L3:V2:max:quick@3",
            "--format",
            "parquet",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "wrote 2 tests" in res.output
    camp = open_campaign(out)
    assert camp.test_ids == ("T01", "T02")
    e = camp.entry("T02")
    assert e.seed == 6 and e.nominal is False
    assert e.faults == (Fault("L3", "V2", 5.0, 0.01, 0.5),)  # file time = 3 s + ignition 2 s
    rec = camp.load("T01")
    assert rec.meta.faults == (Fault("L3", "V2", 3.0, 0.01, 0.5),)
    assert rec.sample_rate_hz == pytest.approx(200.0)
    assert rec.t[-1] == pytest.approx(6.0)
    assert camp.info.reference["V2"]["volume2_m3"] == pytest.approx(3e-4)


def test_simulate_refuses_to_overwrite_without_force(tmp_path):
    args = ["simulate", str(tmp_path / "c"), "--duration", "1", "--rate", "50", "--format", "csv"]
    assert runner.invoke(app, args).exit_code == 0
    res = runner.invoke(app, args)
    assert res.exit_code == 2
    assert "already exists; pass --force" in res.output
    assert runner.invoke(app, [*args, "--force"]).exit_code == 0


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("L3:V9:max:quick@18", "unknown section 'V9'"),
        ("L3:V2:max:quick", "missing '@ONSET'"),
        ("L3:V2:huge:quick@18", "intensity 'huge' is not a number"),
        ("L3:V2:max@18", "expected 4 fields"),
        ("L7:V2:max:quick@18", "unknown fault kind 'L7'"),
        ("bias:V2.P9:100:quick@18", "unknown channel 'V2.P9'"),
        ("L2:V2:1.5:quick@18", "must be in [0, 1)"),
        ("L1:V2:max:quick@18", "its section is 'GH2'"),
        ("L3:V2:max:sometimes@18", "transient 'sometimes' is not a number"),
        ("L3:V2:max:quick@soon", "onset 'soon' is not a number"),
    ],
)
def test_bad_fault_spec_is_one_line_exit_2(tmp_path, spec, message):
    res = runner.invoke(app, ["simulate", str(tmp_path / "x"), "--fault", spec])
    assert res.exit_code == 2
    assert res.output.startswith("workbench: error: ")
    assert message in res.output
    assert res.output.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_onset_after_the_end_is_refused(tmp_path):
    res = runner.invoke(
        app, ["simulate", str(tmp_path / "x"), "--duration", "5", "--fault", "L1:GH2:low:slow@8"]
    )
    assert res.exit_code == 2
    assert "not before the test's end" in res.output


def test_fault_grammar_names_and_numbers():
    assert parse_fault_spec("L3:V2:max:quick@18") == Fault("L3", "V2", 18.0, 0.01, 0.5)
    assert parse_fault_spec("L1:GH2:low:slow@40") == Fault("L1", "GH2", 40.0, 2.0, 0.1)
    assert parse_fault_spec("L2:V2:0.25:0.5@12.5") == Fault("L2", "V2", 12.5, 0.5, 0.25)
    assert parse_fault_spec("drift:V3.T_out:0.05:0@30") == Fault(
        "drift", "V3", 30.0, 0.0, 0.05, channel="V3.T_out"
    )


def test_preset_rejects_test_options(tmp_path):
    res = runner.invoke(
        app, ["simulate", str(tmp_path / "p"), "--preset", "campaign_2014", "--tests", "3"]
    )
    assert res.exit_code == 2
    assert "--preset fixes its tests" in res.output
    res = runner.invoke(
        app, ["simulate", str(tmp_path / "p"), "--preset", "campaign_2014", "--duration", "30"]
    )
    assert res.exit_code == 2
    res = runner.invoke(app, ["simulate", str(tmp_path / "p"), "--preset", "nope"])
    assert res.exit_code == 2 and "unknown preset 'nope'" in res.output


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"rate_hz": 0.0}, "sample rate 0.0 Hz must be positive"),
        ({"duration_s": -1.0}, "duration -1.0 s must be positive"),
        ({"ignition_s": 0.1}, "no time for the water flow"),
        ({"operating_point": OperatingPoint(80.0, 4.5)}, "outside the bench envelope"),
        ({"faults": (Fault("L3", "V2", 40.0),)}, "not before the test's end"),
    ],
)
def test_bad_spec_raises_workbench_error(changes, message):
    with pytest.raises(WorkbenchError, match=re.escape(message)):
        simulate(replace(SimSpec(duration_s=10.0), **changes))


def test_simulate_campaign_refuses_unknown_format_and_file_as_folder(tmp_path):
    with pytest.raises(WorkbenchError, match="unknown format 'xls'"):
        simulate_campaign(tmp_path / "c", "c", [SimSpec(duration_s=1.0)], fmt="xls")
    a_file = tmp_path / "f"
    a_file.write_text("x")
    with pytest.raises(WorkbenchError, match="exists and is not a folder"):
        simulate_campaign(a_file, "c", [SimSpec(duration_s=1.0)], fmt="csv")
    assert a_file.read_text() == "x"
