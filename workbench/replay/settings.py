"""Which diagnoser settings a replay uses, and the call that runs the diagnosers.

With ``--settings`` files, each file is one run (``A``, then ``B``). Without, the settings are
calibrated on the campaign's nominal tests (``nominal = true`` in ``campaign.toml``); with no
nominal test the defaults are used (each diagnoser still identifies its reference on the test's
own early steady-state interval, as the paper does).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from workbench.diag.base import Trace
from workbench.record import TestRecord

if TYPE_CHECKING:
    from workbench.replay.run import ReplaySource, SettingsRun

__all__ = ["resolve", "diagnose", "settings_text"]

LABELS = ("A", "B")


def settings_text(settings: Any, header: Sequence[str] = ()) -> str:
    """The settings as TOML text (for the recording's settings document), with a settings
    file's header (what its diagnosers can detect) when it came from one."""
    from workbench.diag.settings import settings_text as toml_text

    return str(toml_text(settings, header))


def resolve(settings_files: Sequence[str | Path], source: ReplaySource) -> list[SettingsRun]:
    """One :class:`SettingsRun` per file, or one calibrated (or default) run."""
    from workbench import diag
    from workbench.diag.settings import header_lines
    from workbench.replay.run import SettingsRun

    runs = []
    if settings_files:
        for label, path in zip(LABELS, settings_files, strict=False):
            settings = diag.load_settings(Path(path))
            runs.append(
                SettingsRun(
                    label,
                    Path(path).name,
                    settings,
                    diag.settings_hash(settings),
                    settings_text(settings, header_lines(Path(path).read_text())),
                )
            )
        return runs
    from workbench.diag.calibrate import calibrate_on_nominal

    settings, ids = (
        calibrate_on_nominal(source.campaign) if source.campaign else (diag.default_settings(), [])
    )
    if ids:
        origin = f"calibrated on {len(ids)} nominal test" + ("s" if len(ids) > 1 else "")
    else:
        origin = "defaults"
    return [
        SettingsRun("A", origin, settings, diag.settings_hash(settings), settings_text(settings))
    ]


def diagnose(record: TestRecord, settings: Any, sections: Sequence[str]) -> list[Trace]:
    """Every diagnoser on each branch of ``sections``."""
    from workbench import diag

    return list(diag.run_diagnosers(record, settings, sections=sections))
