"""``diagnose``: every diagnoser on a test file or on every test of a campaign folder (a
:class:`workbench.sources.Source`), with the settings of a file, calibrated on the campaign's
nominal tests, or the defaults (a :class:`workbench.sources.SettingsRun`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.diag.output import summary_rows, traces_columns
from workbench.diag.run import missing_inputs, needs_text, run_diagnosers
from workbench.diag.settings import Settings, settings_hash
from workbench.errors import WorkbenchError

if TYPE_CHECKING:
    from workbench.sources import SettingsRun, Source

__all__ = ["DiagnoseResult", "diagnose_source"]


@dataclass
class DiagnoseResult:
    """What :func:`diagnose_source` found: the settings used, per-test summaries and the full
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


def diagnose_source(source: Source, run: SettingsRun) -> DiagnoseResult:
    """Run every diagnoser on every test of ``source`` (a campaign folder or a test file,
    see :func:`workbench.sources.open_source`) with the settings of ``run``."""
    from workbench.diag.sensor import sensor_pass, sensor_settings_of

    settings: Settings = run.settings
    result = DiagnoseResult(settings, run.source, run.digest or settings_hash(settings))
    campaign = source.campaign
    sensor = sensor_settings_of(campaign, settings)
    records = [(t.id, t.file, t.load) for t in source.tests]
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
