"""Fixtures of the command-line tests: one small simulated campaign shared by the module."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from workbench.cli.main import app


def simulate(folder: Path, *args: str) -> Path:
    """``workbench simulate FOLDER ARGS`` (short tests at 100 Hz); fails the test if it fails."""
    result = CliRunner().invoke(
        app, ["simulate", str(folder), "--duration", "8", "--rate", "100", *args]
    )
    assert result.exit_code == 0, result.output
    return folder


@pytest.fixture(scope="session")
def faulty_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two simulated tests that both carry an L3 leak on V2 at +5 s (no nominal test)."""
    return simulate(
        tmp_path_factory.mktemp("cli") / "leak", "-n", "2", "--fault", "L3:V2:max:quick@5"
    )


@pytest.fixture(scope="session")
def nominal_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One nominal simulated test."""
    return simulate(tmp_path_factory.mktemp("cli") / "nominal", "-n", "1", "--seed", "3")
