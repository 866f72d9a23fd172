"""Sensor validation: per-channel checks (stuck, spikes, range, dropouts) and analytical
redundancy between channels (orifice law, outlet law, supply pressure across branches, water
energy balance, inlet temperature across branches).

Every check is a diagnoser of the contract (:class:`~workbench.diag.base.Diagnoser`); their
registry is ``SENSOR_CHECKS`` (:data:`workbench.diag.registry.SENSOR_REGISTRY`).

Public API::

    sensor = calibrate_sensors(nominal_records, settings)   # or default_sensor_settings
    traces = run_sensor_checks(record, settings, sensor)    # list[Trace]
    # every command runs them through the pipeline (workbench.diag.pipeline), after the
    # diagnosers and before the isolation
    SENSOR_CHECKS                                           # name -> class

The check modules sit below the diagnoser registry (which lists them), the calibration and
the functions here above the diagnoser settings: this package's names are therefore imported
when first used (:func:`__getattr__`), so that importing a check module does not import the
settings.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from workbench.campaign import Campaign
    from workbench.diag.base import Trace
    from workbench.diag.sensor.base import SensorCheck
    from workbench.diag.sensor.calibrate import calibrate_sensors, default_sensor_settings
    from workbench.diag.sensor.dropout import gaps
    from workbench.diag.sensor.registry import (
        CHANNEL_CHECKS,
        RELATION_CHECKS,
        SENSOR_CHECKS,
        build_sensor_check,
    )
    from workbench.diag.sensor.settings import SensorGeneral, SensorSettings
    from workbench.diag.settings import Settings
    from workbench.record import TestRecord

__all__ = [
    "SENSOR_CHECKS",
    "CHANNEL_CHECKS",
    "RELATION_CHECKS",
    "SensorCheck",
    "SensorGeneral",
    "SensorSettings",
    "build_sensor_check",
    "calibrate_sensors",
    "default_sensor_settings",
    "gaps",
    "run_sensor_checks",
    "sensor_settings_for",
    "sensor_settings_of",
]

#: Public name -> the module defining it (imported on first use).
_LAZY: dict[str, str] = {
    "SENSOR_CHECKS": "registry",
    "CHANNEL_CHECKS": "registry",
    "RELATION_CHECKS": "registry",
    "build_sensor_check": "registry",
    "SensorCheck": "base",
    "SensorGeneral": "settings",
    "SensorSettings": "settings",
    "calibrate_sensors": "calibrate",
    "default_sensor_settings": "calibrate",
    "gaps": "dropout",
}


def __getattr__(name: str) -> Any:
    """The public names of the check modules, imported on first use (any other name, a
    submodule included, is not resolved here)."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from workbench.diag.sensor import base, calibrate, dropout, registry, settings

    modules = {"base": base, "calibrate": calibrate, "dropout": dropout, "registry": registry,
               "settings": settings}  # fmt: skip
    return getattr(modules[_LAZY[name]], name)


def run_sensor_checks(
    record: TestRecord,
    settings: Settings,
    sensor: SensorSettings | None = None,
    checks: Iterable[str] | None = None,
) -> list[Trace]:
    """Every requested sensor check (default: all) on every branch whose channels the record
    carries, as traces keyed ``"<check>/<section>"``; the a-priori sensor settings when
    ``sensor`` is not given."""
    from workbench.diag.sensor.calibrate import default_sensor_settings
    from workbench.diag.sensor.registry import run_checks

    sensor = default_sensor_settings(settings) if sensor is None else sensor
    return run_checks(record, settings, sensor, checks)


def sensor_settings_for(path: str | Path, settings: Settings) -> SensorSettings:
    """Sensor-check settings for a test file or campaign folder: calibrated on the campaign's
    nominal tests when there are any, else the a-priori defaults."""
    from workbench.campaign import find_campaign_of, open_campaign
    from workbench.diag.sensor.calibrate import default_sensor_settings

    path = Path(path)
    if path.is_dir():
        campaign = open_campaign(path)
    else:
        found = find_campaign_of(path)
        if found is None:
            return default_sensor_settings(settings)
        campaign = found[0]
    return sensor_settings_of(campaign, settings)


def sensor_settings_of(
    campaign: Campaign | None, settings: Settings, about: str = ""
) -> SensorSettings:
    """Sensor-check settings for ``campaign`` (``None``: a test file outside any campaign):
    those ``settings`` carry (a settings file's ``[sensor]`` tables), with the channel noise
    of their KF-P and KF-T blocks; else calibrated on the campaign's nominal tests, said on
    stderr (the a-priori defaults, as the diagnosers', when there is none). ``about`` names
    the settings in that message (``CURRENT (old.toml)``), where a command runs several."""
    import sys

    from workbench.diag.sensor.calibrate import (
        calibrate_sensors,
        channel_noise,
        default_sensor_settings,
    )

    if settings.sensor is not None:
        return replace(settings.sensor, noise=channel_noise(settings))
    ids = [] if campaign is None else [e.id for e in campaign.entries if e.nominal is True]
    if campaign is None or not ids:
        return default_sensor_settings(settings)
    which = "these settings carry" if about else "the settings carry"
    print(f"sensor checks{' of ' + about if about else ''}: calibrated on {len(ids)} nominal "
          f"test(s) of {campaign.name} ({which} no [sensor] tables)", file=sys.stderr)  # fmt: skip
    return calibrate_sensors([campaign.load(i) for i in ids], settings)
