"""``replay``: no viewer without a display is an error; uncalibrated settings are said."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from workbench.cli.main import app
from workbench.replay.describe import describe_rrd
from workbench.sources import DEFAULTS_LABEL


@pytest.fixture(scope="module")
def replayed(faulty_campaign: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple:
    """The faulty campaign (no nominal test) replayed once, with --spawn and no display."""
    out = tmp_path_factory.mktemp("replay") / "leak.rrd"
    mp = pytest.MonkeyPatch()
    mp.delenv("DISPLAY", raising=False)
    mp.delenv("WAYLAND_DISPLAY", raising=False)
    try:
        result = CliRunner().invoke(
            app, ["replay", str(faulty_campaign), "-o", str(out), "--spawn"]
        )
    finally:
        mp.undo()
    return result, out


def test_spawn_without_a_display_says_so_and_exits_2(replayed: tuple) -> None:
    result, out = replayed
    assert result.exit_code == 2, result.output
    assert out.is_file()  # the recording is written before the viewer is tried
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("workbench: error: no viewer could start: no display")
    assert f"rerun {out}" in lines[0] and "--serve" in lines[0]


def test_spawn_opens_an_existing_recording_instead_of_refusing_it(
    replayed: tuple, faulty_campaign: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, out = replayed
    before = out.stat().st_mtime_ns
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    again = CliRunner().invoke(app, ["replay", str(faulty_campaign), "-o", str(out), "--spawn"])
    lines = again.stderr.strip().splitlines()
    assert lines[0].startswith(f"opening the existing recording {out} (written ")
    assert "pass --force to rebuild it" in lines[0]
    assert lines[-1].startswith("workbench: error: no viewer could start")  # no display here
    assert out.stat().st_mtime_ns == before  # opened as it is, not rebuilt
    plain = CliRunner().invoke(app, ["replay", str(faulty_campaign), "-o", str(out)])
    assert plain.exit_code == 2 and "--force" in plain.output  # without a viewer: refused


def test_uncalibrated_defaults_are_said_in_the_summary(replayed: tuple) -> None:
    result, out = replayed
    assert "note: no nominal test to calibrate on" in result.stdout
    assert "uncalibrated" in result.stdout
    assert f"wrote {out}" in result.stdout and "done in" in result.stdout


def test_uncalibrated_defaults_are_flagged_in_the_recording(replayed: tuple) -> None:
    _, out = replayed
    settings = describe_rrd(out).properties["settings_A"]
    assert settings["calibrated"] is False
    assert settings["source"] == DEFAULTS_LABEL == "defaults (no nominal test)"


def test_a_calibrated_replay_has_no_note(nominal_campaign: Path, tmp_path: Path) -> None:
    out = tmp_path / "nominal.rrd"
    result = CliRunner().invoke(app, ["replay", str(nominal_campaign), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "note:" not in result.stdout and "calibrated on 1 nominal test" in result.stdout
    assert "calibrated" not in describe_rrd(out).properties["settings_A"]
