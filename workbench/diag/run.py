"""Run every diagnoser on every branch of a test: the diagnosers stage of the pipeline
(:mod:`workbench.diag.pipeline`) alone, for calibration and the capability studies."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from workbench.diag.base import Diagnoser, Trace
from workbench.diag.pipeline import Pipeline, missing_inputs, needs_text, unknown_diagnoser
from workbench.diag.registry import REGISTRY
from workbench.diag.settings import Settings, default_settings
from workbench.record import TestRecord

__all__ = [
    "build",
    "missing_inputs",
    "needs_text",
    "run_diagnosers",
]


def build(
    name: str, section: str, settings: Settings, record: TestRecord | None = None
) -> Diagnoser[Any]:
    """A fresh diagnoser ``name`` on branch ``section`` with its settings; given the
    ``record`` it will run on, its arming window ends ``end_margin_s`` before the record's
    end (archived tests end with a shutdown)."""
    try:
        cls = REGISTRY[name]
    except KeyError:
        raise unknown_diagnoser(name) from None
    general = settings.general
    if record is not None and record.n_samples:
        general = general.for_record(float(record.t[-1]))
    return cls(section, settings.get(name, section), general)


def run_diagnosers(
    record: TestRecord,
    settings: Settings | None = None,
    sections: Iterable[str] | None = None,
    diagnosers: Iterable[str] | None = None,
    workers: int | None = None,
) -> list[Trace]:
    """Every requested diagnoser (default: those ``settings`` enables) on every requested
    branch (default: all), as a list of :class:`Trace` ordered by diagnoser then section. A
    branch whose channels a diagnoser needs are absent from the record is skipped for that
    diagnoser (its :meth:`~workbench.diag.base.Diagnoser.lacking` hook decides: redlines run
    on whatever channels are present). ``workers``: threads (default: one per core for a long
    test); ``1`` runs everything in the calling thread. A diagnoser that raises (a degenerate
    calibration) raises here too."""
    settings = default_settings(record.sample_rate_hz) if settings is None else settings
    pipeline = Pipeline(
        settings,
        sections=None if sections is None else tuple(sections),
        diagnosers=None if diagnosers is None else tuple(diagnosers),
        workers=workers,
        strict=True,
    )
    return pipeline.analyse(record).diagnosers
