"""``--format csv|json`` of info, diagnose and check: SI values, the unit named per field."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.campaign import open_campaign
from workbench.cli.main import app
from workbench.cli.tables import num

runner = CliRunner()


def _run(*args: str | Path) -> str:
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code in (0, 1), result.output
    return result.stdout


def test_info_csv_and_json_are_si_and_agree(faulty_campaign: Path) -> None:
    rows = list(csv.DictReader(io.StringIO(_run("info", faulty_campaign, "--format", "csv"))))
    objects = json.loads(_run("info", faulty_campaign, "--format", "json"))
    assert len(rows) == len(objects) > 0
    record = open_campaign(faulty_campaign).load("T01")
    p1 = next(r for r in objects if r["test"] == "T01" and r["channel"] == "V2.P1")
    assert p1["unit"] == "Pa"
    assert p1["min"] == pytest.approx(float(np.nanmin(record["V2.P1"])), rel=1e-6)
    assert p1["max"] > 1e6  # tens of bar, in Pa
    row = next(r for r in rows if r["test"] == "T01" and r["channel"] == "V2.P1")
    assert float(row["max"]) == pytest.approx(p1["max"])
    assert {"duration_s", "missing_pct", "rate_hz"} <= set(row)


def test_info_table_is_in_display_units(faulty_campaign: Path) -> None:
    out = _run("info", faulty_campaign)
    row = next(line for line in out.splitlines() if "V2.P1 " in line)
    assert "bar" in row and "Pa" not in row and "e+0" not in row
    assert "°C" in next(line for line in out.splitlines() if "V2.T_out " in line)
    campaign = open_campaign(faulty_campaign)
    top_pa = max(float(np.nanmax(campaign.load(t)["V2.P1"])) for t in ("T01", "T02"))
    assert f"{top_pa / 1e5:.3f}" in row  # Pa -> bar, three decimals


def test_diagnose_json_lists_every_diagnoser_and_branch(faulty_campaign: Path) -> None:
    objects = json.loads(_run("diagnose", faulty_campaign, "--format", "json"))
    keys = {(o["test"], o["key"]) for o in objects}
    assert ("T01", "KF-P/V2") in keys and ("T02", "PI/V1") in keys
    leak = next(o for o in objects if o["test"] == "T01" and o["key"] == "KF-P/V2")
    assert leak["alarms"] >= 1 and leak["first_alarm_s"] >= 5.0  # the leak at +5 s
    assert 0.0 < leak["flagged_share"] <= 1.0  # a fraction, not a percentage
    text = _run("diagnose", faulty_campaign, "--format", "csv")
    assert text.splitlines()[0] == "test,key,alarms,first_alarm_s,flagged_share,not_run"
    assert "settings:" not in text and "done in" not in text  # stdout is the table alone


def test_check_csv_has_a_row_per_test_and_settings(
    faulty_campaign: Path, nominal_campaign: Path, tmp_path: Path
) -> None:
    settings = tmp_path / "s.toml"
    r = runner.invoke(app, ["calibrate", str(nominal_campaign), "-o", str(settings)])
    assert r.exit_code == 0, r.output
    result = runner.invoke(
        app,
        [
            "check",
            str(faulty_campaign),
            "--settings",
            str(settings),
            "--workers",
            "0",
            "--format",
            "csv",
        ],  # fmt: skip
    )
    assert result.exit_code in (0, 1), result.output
    rows = list(csv.DictReader(io.StringIO(result.stdout)))
    assert [(r["test"], r["settings"]) for r in rows] == [
        ("T01", "NEW"), ("T01", "CURRENT"), ("T02", "NEW"), ("T02", "CURRENT")
    ]  # fmt: skip
    passed = {r["passed"] for r in rows if r["settings"] == "NEW"}
    assert passed == {str(result.exit_code == 0)}
    assert all(r["first_alarm_s"] == "" or float(r["first_alarm_s"]) >= 0 for r in rows)


def test_num_never_mixes_notations() -> None:
    assert num(92050.3) == "92050"
    assert num(4.52158e6) == "4521580"
    assert num(0.91953) == "0.9195"
    assert num(float("nan")) == "-"
