"""``workbench diagnose`` runs the sensor checks and prints the verdict of each test."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from workbench.cli.main import app


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two nominal tests and one with V2.P2 stuck at 8 s and V1.Q losing 5 % of its samples."""
    from workbench.record import Fault
    from workbench.sim import SimSpec, simulate_campaign

    out = tmp_path_factory.mktemp("sens") / "camp"
    faults = (
        Fault("stuck", "V2", 8.0, 0.0, 0.0, channel="V2.P2"),
        Fault("dropout", "V1", 10.0, 0.0, 0.05, channel="V1.Q"),
    )
    specs = [
        SimSpec(test_id="N01", duration_s=14.0, rate_hz=200.0, seed=21),
        SimSpec(test_id="N02", duration_s=14.0, rate_hz=200.0, seed=22),
        SimSpec(test_id="S01", duration_s=14.0, rate_hz=200.0, seed=23, faults=faults),
    ]
    simulate_campaign(out, "sens", specs)
    return out


def test_diagnose_prints_the_stuck_channel_and_the_gaps(campaign: Path) -> None:
    r = CliRunner().invoke(app, ["diagnose", str(campaign)])
    assert r.exit_code == 0, r.output
    s01 = r.output.split("S01:")[1]
    assert "stuck/V2" in s01
    verdicts = [line for line in s01.splitlines() if line.strip().startswith("verdict")]
    assert any(line.endswith("V2.P2 stuck") for line in verdicts), verdicts
    first = next(line for line in verdicts if line.endswith("V2.P2 stuck")).split()[1]
    assert 8.0 <= float(first) < 9.0  # within a second of the onset
    gaps = next(line for line in verdicts if "V1.Q dropout" in line)
    assert "gaps" in gaps and "first at 1" in gaps  # after the 10 s onset
    assert "N01: no flag" in r.output and "N02: no flag" in r.output
