"""``diagnose``: every diagnoser on a test file or on every test of a campaign folder (a
:class:`workbench.sources.Source`), with the settings of a file, calibrated on the campaign's
nominal tests, or the defaults (a :class:`workbench.sources.SettingsRun`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.diag.output import summary_rows, traces_columns
from workbench.diag.pipeline import Pipeline
from workbench.diag.settings import Settings, settings_hash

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
    #: per test, the diagnosers and checks not run for lack of channels (``Analysis.missing``)
    skipped: list[tuple[str, dict[str, tuple[str, ...]]]] = field(default_factory=list)
    #: per test, ``"<name>/<branch>"`` -> why it did not run (``Analysis.not_run``)
    not_run: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    #: per test, the screening's data-quality lines (``Analysis.quality``)
    quality: list[tuple[str, list[str]]] = field(default_factory=list)
    #: per test, the isolation of its flags (see :mod:`workbench.diag.isolation`)
    verdicts: list[tuple[str, Any]] = field(default_factory=list)


def diagnose_source(source: Source, run: SettingsRun) -> DiagnoseResult:
    """Run the analysis pipeline (:mod:`workbench.diag.pipeline`: every diagnoser, sensor
    check and the isolation) on every test of ``source`` (a campaign folder or a test file,
    see :func:`workbench.sources.open_source`) with the settings of ``run``."""
    from workbench.diag.sensor import sensor_settings_of

    settings: Settings = run.settings
    result = DiagnoseResult(settings, run.source, run.digest or settings_hash(settings))
    pipeline = Pipeline(settings, sensor_settings_of(source.campaign, settings))
    for test in source.tests:
        record = test.load()
        analysis = pipeline.analyse(record, record.meta.test_id or test.id).require_ran(test.file)
        result.skipped.append((analysis.test_id, analysis.missing))
        result.not_run.append((analysis.test_id, dict(analysis.not_run)))
        result.quality.append((analysis.test_id, analysis.quality.lines()))
        result.verdicts.append((analysis.test_id, analysis.verdict))
        result.summaries.append((analysis.test_id, summary_rows(analysis.traces)))
        result.tables.append(traces_columns(analysis.test_id, analysis.traces))
    return result
