"""``workbench check`` on a small campaign with a known nominal test and a known anomaly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.diag.base import Trace
from workbench.evaluate.check import check

runner = CliRunner()


def run_cli(*args: str):
    return runner.invoke(app, ["check", *args, "--workers", "0"])


def test_calibrated_settings_pass(small_campaign: Path, settings_files: dict) -> None:
    r = run_cli(str(small_campaign), "--settings", str(settings_files["calibrated"]),
                "--against", str(settings_files["paper"]))  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "PASS" in r.output
    assert "N01: nominal" in r.output and "A01: anomaly L3 V2 at 8.000 s" in r.output
    a01 = r.output.split("A01:")[1]
    assert "L3 detected after" in a01.splitlines()[1]  # the NEW line
    assert "isolated: L3 leak, V2" in a01.splitlines()[1]
    assert "verdict" in a01 and "L3 leak, V2" in a01.split("gained")[0]
    assert (
        "NEW     false alarms on 0/3 tests (2 nominal); missed or misplaced 0/1 annotated anomalies"
        in r.output
    )
    # the paper's lambda = 2 at 1 kHz alarms on the nominal tests: lost when moving to NEW
    assert "CURRENT false alarms on 3/3 tests (2 nominal)" in r.output
    n01 = r.output.split("N01:")[1].split("N02:")[0]
    assert "lost: -" not in n01


def test_paper_setting_fails_on_nominal_tests(small_campaign: Path, settings_files: dict) -> None:
    r = run_cli(str(small_campaign), "--settings", str(settings_files["paper"]))
    assert r.exit_code == 1, r.output
    assert "FAIL: NEW raises false alarms" in r.output
    assert "FALSE ALARM" in r.output
    # on the anomalous test, the alarms raised before the onset are false alarms too
    a01 = r.output.split("A01:")[1].splitlines()[1]
    assert "(before the onset)" in a01


def test_blind_thresholds_leave_the_sensor_checks(
    small_campaign: Path, settings_files: dict
) -> None:
    # no diagnoser of NEW can trip; the sensor checks, calibrated on the campaign's nominal
    # tests, still see the leak through the orifice and outlet laws and isolate it
    r = run_cli(str(small_campaign), "--settings", str(settings_files["blind"]),
                "--against", str(settings_files["calibrated"]))  # fmt: skip
    assert r.exit_code == 0, r.output
    # each message about calibrating the checks names the settings it is about
    for about in ("NEW (blind.toml)", "CURRENT (calibrated.toml)"):
        assert (f"sensor checks of {about}: calibrated on 2 nominal test(s) of "
                f"{small_campaign.name} (these settings carry no [sensor] tables)"
                in r.output)  # fmt: skip
    a01 = r.output.split("A01:")[1].splitlines()
    assert "isolated: L3 leak, V2 (orifice+, outlet+" in a01[1]
    assert "KF-P/V2" not in a01[1] and "orifice/V2" in a01[1]
    lost = next(line for line in a01 if "lost:" in line)
    assert "KF-P/V2" in lost.split("lost:")[1]


def test_report_object_and_dask_equal_serial(
    small_campaign: Path, settings_files: dict, dask_address: str
) -> None:
    serial = check(small_campaign, settings_files["calibrated"], settings_files["paper"],
                   workers=0)  # fmt: skip
    dask = check(small_campaign, settings_files["calibrated"], settings_files["paper"],
                 scheduler=dask_address)  # fmt: skip
    assert [t.runs for t in serial.tests] == [t.runs for t in dask.tests]
    a01 = next(t for t in serial.tests if t.test_id == "A01")
    delay, key = a01.runs["NEW"].detection(0)
    assert 0.0 <= delay < 1.0 and key.endswith("/V2")


def test_bad_inputs_exit_2(small_campaign: Path, settings_files: dict, tmp_path: Path) -> None:
    r = run_cli(str(tmp_path / "nowhere"), "--settings", str(settings_files["calibrated"]))
    assert r.exit_code == 2
    assert "workbench: error:" in r.output and "no such file or folder" in r.output
    bad = tmp_path / "bad.toml"
    bad.write_text("[PI.V2]\nlambdaa = 3.0\n")
    r = run_cli(str(small_campaign), "--settings", str(bad))
    assert r.exit_code == 2
    assert "bad.toml" in r.output and "unknown key 'lambdaa'" in r.output
    assert "Traceback" not in r.output


def test_rrd_holds_both_settings_side_by_side(small_campaign: Path, settings_files: dict,
                                               tmp_path: Path) -> None:  # fmt: skip
    from workbench.replay.layout import flag_path
    from workbench.replay.readback import read_properties, read_rrd

    rrd = tmp_path / "check.rrd"
    r = run_cli(str(small_campaign), "--settings", str(settings_files["calibrated"]),
                "--against", str(settings_files["paper"]), "--rrd", str(rrd))  # fmt: skip
    assert r.exit_code == 0, r.output
    assert f"wrote {rrd}" in r.output
    entities = read_rrd(rrd)
    for label in ("A", "B"):  # A = NEW, B = CURRENT
        assert flag_path("A01", label, "V2", "KF-P") in entities
    props = str(read_properties(rrd))
    assert "calibrated.toml" in props and "paper.toml" in props
    r = run_cli(
        str(small_campaign), "--settings", str(settings_files["calibrated"]), "--rrd", str(rrd)
    )
    assert r.exit_code == 2 and "already exists" in r.output  # never clobbered silently


def _trace(key: str, t: np.ndarray, on_s: float, **extra: np.ndarray) -> Trace:
    diagnoser, section = key.split("/")
    flag = t >= on_s
    z = np.zeros(t.size)
    return Trace(diagnoser, section, t, z, z, z, z, z, z, 1.0, flag, z.astype(np.int8),
                 extra=extra)  # fmt: skip


def test_scoring_credits_only_the_faulted_place() -> None:
    from workbench.diag.isolation import isolate
    from workbench.evaluate.check import TestCheck, _verdict, on_place, score_run
    from workbench.record import Fault

    t = np.arange(0.0, 40.0, 0.01)
    drift = Fault("drift", "V3", 30.0, 0.0, 0.05, channel="V3.T_out")
    # a V1 alarm from before the onset: a false alarm, never the drift's detection
    early = _trace("KF-P/V1", t, 1.0)
    traces = [early]
    run = score_run(traces, isolate(traces), (drift,), False)
    assert not run.faults[0].detected and run.false == (("KF-P/V1", "before the onset"),)
    check = TestCheck("T10", False, (drift,), {"NEW": run})
    assert check.false_alarm("NEW") and check.missed("NEW") == [drift]
    assert _verdict(check, "NEW") == "drift MISSED; FALSE ALARM KF-P/V1 (before the onset)"
    # the energy balance and the heating relation of V3 moving after the onset: detected on
    # the branch, and isolated (the energy balance alone fits a wall-probe fault as well)
    energy = _trace("energy/V3", t, 33.5)
    energy.s1[t >= 33.5] = 5.0  # the upper sum above the threshold: a positive residual
    heating = _trace("heating/V3", t, 33.6)
    heating.s1[t >= 33.6] = 5.0
    silent = [_trace(f"{r}/V3", t, 99.0) for r in ("orifice", "outlet", "inlet", "wall")]
    moved = [energy, heating, *silent]
    run = score_run(moved, isolate(moved), (drift,), False)
    assert run.faults[0].delay_s == pytest.approx(3.5) and run.faults[0].isolated
    assert run.faults[0].verdict == "V3.T_out bias/drift + (energy+, heating+)"
    assert run.false == ()
    assert on_place("KF-T/V3", drift) and not on_place("KF-P/V3", drift)  # KF-P reads no T
    assert not on_place("KF-T/V2", drift)
    # a stuck channel: its own flag row is the detection; a stuck flag elsewhere is not
    stuck = Fault("stuck", "V1", 25.0, 0.0, 0.0, channel="V1.P2")
    rows = {
        f"flag.{s}": np.zeros(t.size, bool) for s in ("P1", "P2", "Q", "T_in", "T_out", "T_wall")
    }
    rows["flag.P2"] = t >= 25.3
    st = _trace("stuck/V1", t, 25.3, **rows)
    run = score_run([st], isolate([st]), (stuck,), False)
    assert run.faults[0].by == "stuck/V1.P2" and run.faults[0].delay_s == pytest.approx(0.3)
    assert run.faults[0].isolated and run.faults[0].verdict == "V1.P2 stuck"
    leak = Fault("L3", "V2", 25.0)
    run = score_run([st], isolate([st]), (leak,), False)
    assert not run.faults[0].detected and run.false == (("stuck/V1.P2", "elsewhere"),)
    # a dropout is judged by its gaps, and its lane is no alarm
    dropout = Fault("dropout", "M", 10.0, 0.0, 0.02, channel="M.Q")
    lost = {
        f"flag.{s}": np.zeros(t.size, bool) for s in ("P1", "P2", "Q", "T_in", "T_out", "T_wall")
    }
    lost["flag.Q"][[1200, 1500, 1501]] = True
    dr = _trace("dropout/M", t, 1e9, **lost)
    run = score_run([dr], isolate([dr]), (dropout,), False)
    assert run.alarms == () and run.faults[0].isolated
    assert run.faults[0].delay_s == pytest.approx(2.0) and run.faults[0].verdict == "M.Q dropout"
