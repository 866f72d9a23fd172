"""``diagnose``: every diagnoser on a test file or on every test of a campaign folder, with
the settings of a file, calibrated on the campaign's nominal tests, or the defaults."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from workbench.diag.calibrate import calibrate_on_nominal
from workbench.diag.output import summary_rows, traces_columns
from workbench.diag.run import missing_inputs, needs_text, run_diagnosers
from workbench.diag.settings import Settings, default_settings, load_settings, settings_hash
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

__all__ = ["DiagnoseResult", "diagnose_path"]


@dataclass
class DiagnoseResult:
    """What :func:`diagnose_path` found: the settings used, per-test summaries and the full
    output columns of every test (see :mod:`workbench.diag.output`)."""

    settings: Settings
    settings_source: str
    settings_hash: str
    summaries: list[tuple[str, list[dict[str, Any]]]] = field(default_factory=list)
    tables: list[dict[str, np.ndarray]] = field(default_factory=list)
    #: per test, the diagnosers not run for lack of channels (see :func:`missing_inputs`)
    skipped: list[tuple[str, dict[str, tuple[str, ...]]]] = field(default_factory=list)
    #: per test, the isolation of its flags (see :mod:`workbench.diag.isolation`)
    verdicts: list[tuple[str, Any]] = field(default_factory=list)


def _settings_for(path: Path, settings_file: Path | None) -> tuple[Settings, str]:
    from workbench.campaign import find_campaign_of, open_campaign

    if settings_file is not None:
        return load_settings(settings_file), str(settings_file)
    if path.is_dir():
        campaign = open_campaign(path)
    else:
        found = find_campaign_of(path)
        if found is None:
            return default_settings(), "defaults (uncalibrated)"
        campaign = found[0]
    settings, ids = calibrate_on_nominal(campaign)
    if not ids:
        return settings, "defaults (uncalibrated)"
    return settings, f"calibrated on nominal test(s) {', '.join(ids)}"


def diagnose_path(path: str | Path, settings_file: str | Path | None = None) -> DiagnoseResult:
    """Run every diagnoser on a test file or on every test of a campaign folder."""
    from workbench.campaign import load_test, open_campaign
    from workbench.diag.sensor import sensor_pass, sensor_settings_for

    path = Path(path)
    if not path.exists():
        raise WorkbenchError(path, "no such file or folder")
    settings, source = _settings_for(path, Path(settings_file) if settings_file else None)
    result = DiagnoseResult(settings, source, settings_hash(settings))
    sensor = sensor_settings_for(path, settings)
    if path.is_dir():
        campaign = open_campaign(path)
        records: list[tuple[str, Path, Callable[[], TestRecord]]] = [
            (e.id, campaign.path_of(e.id), partial(campaign.load, e.id)) for e in campaign.entries
        ]
    else:
        records = [(path.stem, path, partial(load_test, path))]
    for test_id, file, load in records:
        record = load()
        test_id = record.meta.test_id or test_id
        traces = run_diagnosers(record, settings)
        if not traces:
            raise WorkbenchError(
                file,
                "no diagnoser can run: no branch has the channels they need "
                f"({needs_text(settings.diagnosers)}); "
                "check the names or the campaign's [tags] mapping",
            )
        result.skipped.append((test_id, missing_inputs(record, settings=settings)))
        checks, verdict = sensor_pass(record, settings, sensor, traces)
        traces = [*traces, *checks]
        result.verdicts.append((test_id, verdict))
        result.summaries.append((test_id, summary_rows(traces)))
        result.tables.append(traces_columns(test_id, traces))
    return result
