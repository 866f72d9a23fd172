"""Shared fixtures: a small simulated campaign (two nominal tests and one known anomaly)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

ANOMALY_ONSET_S = 8.0  # test time


@pytest.fixture(scope="session")
def small_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``N01``, ``N02`` nominal; ``A01`` an L3 max quick leak on V2 at 8 s; 15 s tests."""
    from workbench.record import Fault
    from workbench.sim import SimSpec, simulate_campaign

    out = tmp_path_factory.mktemp("camp") / "small"
    leak = Fault("L3", "V2", ANOMALY_ONSET_S, transient_s=0.01, intensity=0.5)
    specs = [
        SimSpec(test_id="N01", duration_s=15.0, seed=11),
        SimSpec(test_id="N02", duration_s=15.0, seed=12),
        SimSpec(test_id="A01", duration_s=15.0, seed=13, faults=(leak,)),
    ]
    simulate_campaign(out, "small", specs)
    return out


@pytest.fixture(scope="session")
def settings_files(small_campaign: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Settings TOML files: calibrated on the nominal tests, the paper's (too sensitive at
    1 kHz), and a blind one (no CUSUM or redline can trip)."""
    from workbench import diag
    from workbench.campaign import open_campaign

    camp = open_campaign(small_campaign)
    calibrated = diag.calibrate([camp.load("N01"), camp.load("N02")])
    blind = calibrated.with_cusum(lambda_=1e12)
    for section in calibrated.table("redline"):
        blind = blind.with_section("redline", section, min_time_s=math.inf)
    folder = tmp_path_factory.mktemp("settings")
    paths = {
        "calibrated": folder / "calibrated.toml",
        "paper": folder / "paper.toml",
        "blind": folder / "blind.toml",
    }
    diag.save_settings(calibrated, paths["calibrated"])
    diag.save_settings(calibrated.with_cusum(lambda_=2.0, delta_sigma=1.0, persist_s=0.0),
                       paths["paper"])  # fmt: skip
    diag.save_settings(blind, paths["blind"])
    return paths
