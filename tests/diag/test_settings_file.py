"""The settings file calibrate writes: header and table comments, rounded values that behave
like the unrounded ones, an unchanged read-back, comments that survive an edit, a hash on
values only."""

from __future__ import annotations

import re

import numpy as np
import pytest
import tomlkit

from workbench.diag import calibrate, load_settings, run_diagnosers, save_settings, settings_hash
from workbench.diag.settings import DIGITS, rounded, settings_text
from workbench.record import TestRecord

HEADER = ["Diagnoser settings calibrated by workbench calibrate", "campaign: demo (T01, T02)"]


@pytest.fixture(scope="module")
def calibrated(make_synth):
    # an irregular rate, as a median of a real time base gives it
    s = calibrate([make_synth(n=8000, seed=1)])
    return s.with_general(rate_hz=1000.0000000000213)


def test_header_table_comments_and_rounded_values(calibrated, tmp_path):
    text = save_settings(calibrated, tmp_path / "s.toml", header=HEADER).read_text()
    lines = text.splitlines()
    assert lines[:2] == [f"# {h}" for h in HEADER]
    assert re.search(r"^\[general\] # Arming window", text, re.M)
    assert re.search(r"^\[KF-P\.V2\] # KF-P on branch V2$", text, re.M)
    assert re.search(r"^# redline: Redlines of one branch", text, re.M)
    assert "rate_hz = 1000.0\n" in text
    for m in re.finditer(r"^\S+ = (-?[0-9.]+(?:e-?\d+)?)$", text, re.M):
        mantissa = m.group(1).lstrip("-").split("e")[0].replace(".", "").lstrip("0")
        assert len(mantissa.rstrip("0")) <= DIGITS, m.group(0)


def test_read_back_unchanged_and_hash_on_values(calibrated, tmp_path):
    path = save_settings(calibrated, tmp_path / "s.toml", header=HEADER)
    back = load_settings(path)
    assert back == rounded(calibrated)
    assert rounded(back) == back  # rounding is idempotent
    assert settings_text(back, HEADER) == path.read_text()
    assert settings_hash(back) == settings_hash(calibrated)
    # comments play no part in the hash; values do
    assert settings_hash(back) == settings_hash(load_settings(save_settings(back, tmp_path / "b")))
    assert settings_hash(back.with_section("PI", "V2", lambda_=7.0)) != settings_hash(back)


def test_comments_survive_an_edit(calibrated, tmp_path):
    path = save_settings(calibrated, tmp_path / "s.toml", header=HEADER)
    doc = tomlkit.parse(path.read_text())
    doc["KF-P"]["V2"]["lambda"] = 12.5
    doc["KF-P"]["V2"]["lambda"].comment("raised by hand after T07")
    path.write_text(tomlkit.dumps(doc))
    text = path.read_text()
    assert text.startswith(f"# {HEADER[0]}\n")
    assert "# raised by hand after T07" in text and "[KF-P.V2] # KF-P on branch V2" in text
    assert load_settings(path).get("KF-P", "V2").lambda_ == 12.5
    # read and written again by tomlkit: unchanged, comments included
    assert tomlkit.dumps(tomlkit.parse(text)) == text


def test_rounded_file_diagnoses_as_the_unrounded_settings(calibrated, make_synth, tmp_path):
    back = load_settings(save_settings(calibrated, tmp_path / "s.toml"))
    rec = make_synth(n=12000, seed=7)
    data = rec.data.copy()
    data[rec.channels.index("V2.P2"), rec.t >= 6.0] -= 0.3e5  # a P2 drop after 6 s
    rec = TestRecord(rec.t, data, rec.channels, rec.meta)
    a = run_diagnosers(rec, calibrated, workers=1)
    b = run_diagnosers(rec, back, workers=1)
    assert [t.key for t in a] == [t.key for t in b]
    assert any(t.flag.any() for t in a)
    for ta, tb in zip(a, b, strict=True):
        assert np.array_equal(ta.flag, tb.flag), ta.key
        assert ta.first_alarm_s == tb.first_alarm_s
        np.testing.assert_allclose(tb.estimate, ta.estimate, rtol=1e-5, equal_nan=True)
        if ta.threshold > 0.0:  # the CUSUM against its threshold, to a thousandth
            assert tb.threshold == pytest.approx(ta.threshold, rel=1e-6)
            np.testing.assert_allclose(
                tb.s1 / tb.threshold, ta.s1 / ta.threshold, rtol=1e-3, atol=1e-3
            )


def test_capability_lines_reach_the_recording_properties(calibrated, tmp_path):
    from workbench.diag.settings import header_lines
    from workbench.replay.properties import capability_lines

    header = [*HEADER, "capability: KF-P/V2  lambda 16", "warning: PI/V1 is effectively disabled"]
    text = save_settings(calibrated, tmp_path / "s.toml", header=header).read_text()
    assert header_lines(text) == header
    assert capability_lines(text) == ("KF-P/V2  lambda 16", "PI/V1 is effectively disabled")
    assert capability_lines(settings_text(calibrated)) == ("", "")
