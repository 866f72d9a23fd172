"""docs/reliability_inputs.md states the limits the code applies."""

from __future__ import annotations

from pathlib import Path

from workbench import checks
from workbench.cli import options

DOC = Path(__file__).resolve().parents[2] / "docs" / "reliability_inputs.md"
FORMATS_DOC = DOC.parent / "formats.md"


def test_the_documented_limits_are_the_code_s() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert f"`{checks.ID_PATTERN}`" in text
    assert f"`{checks.ID_PATTERN}`" in FORMATS_DOC.read_text(encoding="utf-8")
    assert f"0-{options.MAX_WORKERS}" in text
    assert f"at most {options.MAX_SAMPLES:.0e}".replace("+0", "") in text
    assert f"({checks.MAX_EXCERPT} characters" in text


def test_every_command_has_a_row() -> None:
    from workbench.cli.commands import COMMANDS

    text = DOC.read_text(encoding="utf-8")
    for name in COMMANDS:
        assert f"| `{name}" in text, name
