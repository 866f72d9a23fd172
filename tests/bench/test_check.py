"""``workbench check`` on a small campaign with a known nominal test and a known anomaly."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from workbench.bench.check import check
from workbench.cli.main import app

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
    assert "NEW     false alarms on 0/2 nominal tests; missed 0/1 annotated anomalies" in r.output
    # the paper's lambda = 2 at 1 kHz alarms on the nominal tests: lost when moving to NEW
    assert "CURRENT false alarms on 2/2 nominal tests" in r.output
    n01 = r.output.split("N01:")[1].split("N02:")[0]
    assert "lost: -" not in n01


def test_paper_setting_fails_on_nominal_tests(small_campaign: Path, settings_files: dict) -> None:
    r = run_cli(str(small_campaign), "--settings", str(settings_files["paper"]))
    assert r.exit_code == 1, r.output
    assert "FAIL: NEW raises alarms on nominal tests" in r.output
    assert "FALSE ALARM" in r.output


def test_blind_setting_misses_the_anomaly(small_campaign: Path, settings_files: dict) -> None:
    r = run_cli(str(small_campaign), "--settings", str(settings_files["blind"]),
                "--against", str(settings_files["calibrated"]))  # fmt: skip
    assert r.exit_code == 1, r.output
    assert "FAIL: NEW misses annotated anomalies" in r.output
    assert "missed 1/1 annotated anomalies (A01)" in r.output
    a01 = r.output.split("A01:")[1].splitlines()
    assert a01[1].strip().startswith("NEW     L3 missed | no alarm")
    assert "lost: " in a01[3] and "KF-P/V2" in a01[3]


def test_report_object_and_dask_equal_serial(small_campaign: Path, settings_files: dict) -> None:
    serial = check(small_campaign, settings_files["calibrated"], settings_files["paper"],
                   workers=0)  # fmt: skip
    dask = check(small_campaign, settings_files["calibrated"], settings_files["paper"],
                 workers=2)  # fmt: skip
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


def test_verdicts_on_hand_built_outcomes() -> None:
    from workbench.bench.check import RunOutcome, TestCheck, TraceOutcome, _verdict
    from workbench.record import Fault

    drift = Fault("drift", "V3", 30.0, 0.0, 0.05, channel="V3.T_out")
    dropout = Fault("dropout", "M", 40.0, 0.0, 0.02, channel="M.Q")
    silent = RunOutcome(())
    t = TestCheck("T11", False, (drift, dropout), {"NEW": silent})
    assert t.is_anomaly
    assert t.missed("NEW") == [drift]  # the dropout is reported, not judged
    assert _verdict(t, "NEW") == "drift missed; dropout not seen (not judged)"
    only_dropout = TestCheck("T12", False, (dropout,), {"NEW": silent})
    assert not only_dropout.is_anomaly and only_dropout.missed("NEW") == []
    standing = TraceOutcome("KF-P/V3", 3.0, 40, 0.05, (0.0, float("nan")), (True, False))
    fresh = TraceOutcome("PI/V3", 30.2, 1, 0.01, (0.2, float("nan")), (False, False))
    t = TestCheck("T11", False, (drift, dropout), {"NEW": RunOutcome((standing, fresh))})
    assert t.missed("NEW") == []
    assert _verdict(t, "NEW").startswith(
        "drift detected after 0.000 s by KF-P/V3 (alarm already raised before the onset)"
    )
    t = TestCheck("T11", False, (drift,), {"NEW": RunOutcome((fresh,))})
    assert _verdict(t, "NEW") == "drift detected after 0.200 s by PI/V3"
    nominal = TestCheck("T01", True, (), {"NEW": RunOutcome((fresh,))})
    assert nominal.false_alarm("NEW") and _verdict(nominal, "NEW") == "FALSE ALARM"
