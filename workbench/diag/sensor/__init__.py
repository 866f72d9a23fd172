"""Sensor validation: per-channel checks (stuck, spikes, range, dropouts) and analytical
redundancy between channels (orifice law, outlet law, supply pressure across branches, water
energy balance, inlet temperature across branches).

Public API::

    sensor = calibrate_sensors(nominal_records, settings)   # or default_sensor_settings
    traces = run_sensor_checks(record, settings, sensor)    # list[Trace]
    SENSOR_CHECKS                                           # name -> class
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from workbench.channels import SECTIONS
from workbench.diag.base import Trace
from workbench.diag.sensor.base import SensorCheck
from workbench.diag.sensor.calibrate import calibrate_sensors, default_sensor_settings
from workbench.diag.sensor.dropout import DropoutCheck, gaps
from workbench.diag.sensor.energy import EnergyCheck
from workbench.diag.sensor.inlet import InletCheck
from workbench.diag.sensor.orifice import OrificeCheck
from workbench.diag.sensor.outlet import OutletCheck
from workbench.diag.sensor.range_check import RangeCheck
from workbench.diag.sensor.relation import RelationCheck
from workbench.diag.sensor.settings import SensorGeneral, SensorSettings
from workbench.diag.sensor.spike import SpikeCheck
from workbench.diag.sensor.stuck import StuckCheck
from workbench.diag.sensor.supply import SupplyCheck
from workbench.diag.settings import Settings
from workbench.record import TestRecord

if TYPE_CHECKING:
    from workbench.campaign import Campaign
    from workbench.diag.isolation import TestVerdict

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
    "sensor_pass",
    "sensor_settings_for",
]

#: Per-channel checks: name -> class (one flag row per branch signal).
CHANNEL_CHECKS: dict[str, type[SensorCheck]] = {
    "stuck": StuckCheck,
    "spike": SpikeCheck,
    "range": RangeCheck,
    "dropout": DropoutCheck,
}
#: Analytical-redundancy residuals: name -> class.
RELATION_CHECKS: dict[str, type[RelationCheck]] = {
    "orifice": OrificeCheck,
    "outlet": OutletCheck,
    "supply": SupplyCheck,
    "energy": EnergyCheck,
    "inlet": InletCheck,
}
#: Every sensor check: name -> class.
SENSOR_CHECKS: dict[str, type[SensorCheck]] = {**CHANNEL_CHECKS, **RELATION_CHECKS}


def build_sensor_check(
    name: str,
    section: str,
    settings: Settings,
    sensor: SensorSettings,
    record: TestRecord | None = None,
) -> SensorCheck:
    """A fresh check ``name`` on ``section``; given the record, its arming window ends
    ``end_margin_s`` before the record's end, as the diagnosers' does."""
    general = settings.general
    if record is not None and record.n_samples:
        general = general.for_record(float(record.t[-1]))
    return SENSOR_CHECKS[name](section, sensor, general)


def run_sensor_checks(
    record: TestRecord,
    settings: Settings,
    sensor: SensorSettings | None = None,
    checks: Iterable[str] | None = None,
) -> list[Trace]:
    """Every requested sensor check (default: all) on every branch whose channels the record
    carries, as traces keyed ``"<check>/<section>"``."""
    sensor = default_sensor_settings(settings) if sensor is None else sensor
    names = list(SENSOR_CHECKS) if checks is None else list(checks)
    out = []
    for name in names:
        for sec in SECTIONS:
            check = build_sensor_check(name, sec, settings, sensor, record)
            if check.available(record):
                out.append(check.run(record))
    return out


def sensor_settings_for(path: str | Path, settings: Settings) -> SensorSettings:
    """Sensor-check settings for a test file or campaign folder: calibrated on the campaign's
    nominal tests when there are any, else the a-priori defaults."""
    from workbench.campaign import find_campaign_of, open_campaign

    path = Path(path)
    if path.is_dir():
        campaign = open_campaign(path)
    else:
        found = find_campaign_of(path)
        if found is None:
            return default_sensor_settings(settings)
        campaign = found[0]
    return sensor_settings_of(campaign, settings)


def sensor_settings_of(campaign: Campaign, settings: Settings) -> SensorSettings:
    """Sensor-check settings calibrated on ``campaign``'s nominal tests (defaults if none)."""
    ids = [e.id for e in campaign.entries if e.nominal is True]
    if not ids:
        return default_sensor_settings(settings)
    return calibrate_sensors([campaign.load(i) for i in ids], settings)


def sensor_pass(
    record: TestRecord, settings: Settings, sensor: SensorSettings, traces: Sequence[Trace]
) -> tuple[list[Trace], TestVerdict]:
    """The sensor checks of ``record`` and the isolation of all flags (the diagnosers'
    ``traces`` and the checks'): ``(check traces, verdict)``."""
    from workbench.diag.isolation import isolate

    checks = run_sensor_checks(record, settings, sensor)
    return checks, isolate([*traces, *checks])
