"""Unusable data is said: a test too short to arm, or all-NaN, is not reported as "no flag";
``check`` on a campaign without tests is an error, not a PASS."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).parent))

from inputs_helpers import assert_refused, small_record  # noqa: E402

from workbench.cli.main import app  # noqa: E402
from workbench.io import write_test_file  # noqa: E402
from workbench.record import TestRecord  # noqa: E402


def _diagnose(path: Path) -> str:
    result = CliRunner().invoke(app, ["diagnose", str(path)])
    assert result.exit_code == 0, (result.output, result.exception)
    return result.output


def test_a_test_too_short_to_arm_says_not_armed(tmp_path: Path) -> None:
    path = write_test_file(small_record(), tmp_path / "short.mcap")  # 0.5 s
    out = _diagnose(path)
    assert "T01: not armed" in out and "no flag" not in out, out


def test_an_all_nan_test_says_no_valid_samples(tmp_path: Path) -> None:
    n = 1500  # 15 s at 100 Hz: long enough to arm
    t = np.arange(n) / 100.0
    record = TestRecord(t, np.full((3, n), np.nan), ("V2.P1", "V2.P2", "V2.Q"))
    path = write_test_file(record, tmp_path / "nan.mcap")
    out = _diagnose(path)
    assert "no valid samples" in out and "no flag" not in out, out


def test_check_on_zero_tests_is_an_error(tmp_path: Path) -> None:
    from workbench.diag.settings import default_settings, save_settings

    camp = tmp_path / "camp"
    camp.mkdir()
    (camp / "campaign.toml").write_text('[campaign]\nname = "empty"\n')
    save_settings(default_settings(), tmp_path / "s.toml")
    assert_refused(tmp_path, ["check", camp, "--settings", tmp_path / "s.toml"], "no [[test]]")
