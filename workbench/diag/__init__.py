"""Diagnosers of the water circuit (paper section VI): PI, KF-P, KF-T, redlines, CUSUM, and
the contract they share (:class:`Diagnoser`, :data:`REGISTRY`).

Public API::

    settings = load_settings(path)            # strict TOML
    save_settings(settings, path)             # atomic
    settings_hash(settings)                   # provenance digest
    settings = calibrate(records)             # from nominal TestRecords
    traces = run_diagnosers(record, settings) # list[Trace]
    settings.with_cusum(lambda_=2.0, delta_sigma=1.0)
    REGISTRY                                  # name -> class
"""

from workbench.diag.base import Diagnoser, NominalBranch, Status, Step, Trace
from workbench.diag.calibrate import calibrate, calibration_report
from workbench.diag.cusum import expected_false_alarms
from workbench.diag.registry import REGISTRY, cusum_names, default_names, register
from workbench.diag.run import build, run_diagnosers
from workbench.diag.settings import (
    General,
    KFPSettings,
    KFTSettings,
    PISettings,
    RedlineSettings,
    Settings,
    default_settings,
    load_settings,
    save_settings,
    settings_hash,
)

__all__ = [
    "Diagnoser",
    "General",
    "KFPSettings",
    "KFTSettings",
    "NominalBranch",
    "PISettings",
    "REGISTRY",
    "RedlineSettings",
    "Settings",
    "Status",
    "Step",
    "Trace",
    "build",
    "calibrate",
    "calibration_report",
    "cusum_names",
    "default_names",
    "default_settings",
    "expected_false_alarms",
    "load_settings",
    "register",
    "run_diagnosers",
    "save_settings",
    "settings_hash",
]
