"""Usage errors are one line ``workbench: error: ...`` and exit code 2 (no usage block)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from workbench.cli.main import app


def _one_line_error(args: list[str]) -> str:
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, (result.exit_code, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("workbench: error: "), lines[0]
    assert "Usage:" not in result.output and "Traceback" not in result.output
    assert result.stdout == ""
    return lines[0]


def test_unknown_option_of_a_command() -> None:
    line = _one_line_error(["replay", "somewhere", "--bogus"])
    assert "replay: No such option: --bogus" in line
    assert "(see workbench replay --help)" in line


def test_unknown_command() -> None:
    line = _one_line_error(["replai"])
    assert "No such command 'replai'" in line and "workbench --help" in line


def test_unknown_global_option() -> None:
    assert "No such option: --bogus" in _one_line_error(["--bogus", "info", "x"])


def test_missing_argument_is_named_in_capitals() -> None:
    assert "calibrate: Missing argument 'CAMPAIGN'" in _one_line_error(["calibrate", "-o", "x"])


def test_missing_required_option() -> None:
    line = _one_line_error(["calibrate", "somewhere"])
    assert "Missing option" in line and "--output" in line


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["benchmark", "--seeds", "many"], "--seeds"),
        (["replay", "x", "--web-port", "http"], "--web-port"),
        (["simulate", "x", "--duration", "long"], "--duration"),
    ],
)
def test_bad_option_value(args: list[str], option: str) -> None:
    line = _one_line_error(args)
    assert f"Invalid value for '{option}'" in line


def test_option_without_its_value() -> None:
    assert "--settings" in _one_line_error(["diagnose", "x", "--settings"])


def test_bad_choice_of_format_is_an_input_error() -> None:
    line = _one_line_error(["info", "x", "--format", "xml"])
    assert line == "workbench: error: --format xml: choose table, csv, json"
