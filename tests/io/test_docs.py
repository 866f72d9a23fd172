"""docs/formats.md cannot rot: its examples run, and it names every key the code accepts."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from io_helpers import make_record
from typer.testing import CliRunner

from workbench import campaign
from workbench.campaign import CampaignInfo, TestEntry, write_campaign_toml
from workbench.channels import BRANCH_SIGNALS, COMBUSTION_CHANNELS, SECTIONS
from workbench.cli.main import app
from workbench.io import write_test_file
from workbench.units import UNITS

DOC = Path(__file__).resolve().parents[2] / "docs" / "formats.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def test_python_examples_run() -> None:
    blocks = _blocks("python")
    assert blocks
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), {})


def test_console_examples_run(tmp_path: Path) -> None:
    folder = tmp_path / "demo"
    folder.mkdir()
    record = make_record(n_samples=500).with_meta(test_id="T01")
    write_test_file(record, folder / "T01.csv")
    write_campaign_toml(
        CampaignInfo(name="demo", tests=(TestEntry.from_meta(record.meta, "T01.csv"),)),
        folder / "campaign.toml",
    )
    commands = [
        line[2:]
        for block in _blocks("console")
        for line in block.splitlines()
        if line.startswith("$ ")
    ]
    assert commands
    for command in commands:
        words = shlex.split(command.replace("FOLDER", str(folder)))
        assert words[0] == "workbench"
        result = CliRunner().invoke(app, words[1:])
        assert result.exit_code == 0, (command, result.stderr)


@pytest.mark.parametrize(
    "key",
    sorted(
        set(campaign._CAMPAIGN_KEYS)
        | set(campaign._TEST_KEYS)
        | set(campaign._FAULT_KEYS)
        | set(campaign.REFERENCE_KEYS)
        | {"pc_bar", "mr", "tags", "units", "reference"}
    ),
)
def test_every_campaign_key_is_documented(key: str) -> None:
    text = DOC.read_text(encoding="utf-8")
    assert f"`{key}`" in text or f"[{key}" in text or f".{key}]" in text, key


def test_every_unit_section_and_signal_is_documented() -> None:
    text = DOC.read_text(encoding="utf-8")
    for unit in UNITS:
        assert f"`{unit}`" in text, unit
    for name in (*SECTIONS, *BRANCH_SIGNALS, *COMBUSTION_CHANNELS):
        assert name in text, name
