"""Every ``--help`` page reads as a Unix tool's: plain metavars, defaults, an example."""

from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

from workbench.cli.commands import COMMANDS, EXAMPLES
from workbench.cli.main import app
from workbench.io import FORMATS
from workbench.sim.presets import PRESETS

runner = CliRunner()


def _help(*args: str) -> str:
    result = runner.invoke(app, [*args, "--help"])
    assert result.exit_code == 0, result.output
    return result.stdout


@pytest.mark.parametrize("name", list(COMMANDS))
def test_help_page_is_plain_and_has_its_example(name: str) -> None:
    text = _help(name)
    assert text.startswith(f"Usage: workbench {name} [OPTIONS]")
    for python_type in ("<path>", "<int>", "<str>", "<float>", "list[", "{", "…", "range>"):
        assert python_type not in text, (name, python_type)
    assert "--no-" not in text  # flags are --force, --serve, ... alone
    assert f"Example:\n  {EXAMPLES[name]}" in text
    assert "-q, --quiet" in text


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_example_names_only_existing_options(name: str) -> None:
    text = _help(name)
    assert EXAMPLES[name].startswith(f"workbench {name} ")
    for option in re.findall(r"(?<= )--?[a-z][a-z-]*", EXAMPLES[name]):
        assert re.search(rf"(^|[ ,]){re.escape(option)}[ ,\n]", text), (name, option)


def test_defaults_are_shown() -> None:
    assert "[default: 10]" in _help("benchmark")  # --seeds
    assert "[default: 0]" in _help("simulate")  # --seed (None in the signature)
    assert "0.05" in _help("calibrate")  # --target's default comes from the settings
    assert "[default: 9090]" in _help("replay")


def test_output_is_named_one_way_and_old_spellings_are_hidden() -> None:
    for name in ("replay", "calibrate", "diagnose", "check", "sweep", "benchmark"):
        text = _help(name)
        assert "-o, --output PATH" in text, name
        assert "--out " not in text and "--rrd" not in text, name
        assert re.search(r"--force +Replace", text), name


def test_old_output_spellings_still_work(tmp_path) -> None:
    # --out and --rrd are accepted: the command runs up to its first input check
    result = runner.invoke(app, ["check", str(tmp_path), "--settings", "s.toml", "--rrd", "x.txt"])
    assert result.exit_code == 2 and "must be an .rrd file" in result.stderr
    result = runner.invoke(app, ["diagnose", str(tmp_path / "nope"), "--out", "x.txt"])
    assert result.exit_code == 2 and "No such option" not in result.stderr


def test_choices_are_not_stale() -> None:
    simulate = _help("simulate")
    assert "--format " + "|".join(FORMATS) in simulate
    for preset in PRESETS:
        assert preset in simulate
    assert "combustion" in _help("replay")  # --open lists the combustion tab


def test_command_list_is_not_cut() -> None:
    text = _help()
    assert "…" not in text and "..." not in text.split("Commands:")[1]
    for name in COMMANDS:
        assert re.search(rf"^  {name} ", text, flags=re.M), name
    assert "--version" in text and "--quiet" in text


def test_version() -> None:
    from importlib.metadata import version

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"workbench {version('workbench')}"
