"""Where a check or a sweep gets its diagnoser settings from.

A settings file (``--settings``/``--against``) is loaded strictly. Without one, the settings are
calibrated on the campaign's nominal tests (``nominal = true``), as ``workbench replay`` does;
a campaign without a nominal test falls back to the uncalibrated defaults.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from workbench.campaign import Campaign

__all__ = ["LabelledSettings", "settings_from_file", "settings_for_campaign"]


@dataclass(frozen=True)
class LabelledSettings:
    """Settings with where they came from (a file name, or how they were made)."""

    label: str
    source: str
    settings: Any
    digest: str


def settings_from_file(label: str, path: str | Path) -> LabelledSettings:
    from workbench import diag

    settings = diag.load_settings(Path(path))
    return LabelledSettings(label, str(path), settings, diag.settings_hash(settings))


def settings_for_campaign(label: str, campaign: Campaign) -> LabelledSettings:
    """Calibrated on the campaign's nominal tests, or the defaults when it has none."""
    from workbench import diag
    from workbench.diag.calibrate import calibrate_on_nominal

    settings, nominal = calibrate_on_nominal(campaign)
    if nominal:
        source = f"calibrated on {len(nominal)} nominal test" + ("s" if len(nominal) > 1 else "")
    else:
        source = "defaults (no nominal test to calibrate on)"
    return LabelledSettings(label, source, settings, diag.settings_hash(settings))
