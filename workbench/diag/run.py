"""Run every diagnoser on every branch of a test."""

from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.base import Diagnoser, Trace
from workbench.diag.registry import REGISTRY, default_names
from workbench.diag.settings import Settings, default_settings
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

__all__ = [
    "build",
    "missing_inputs",
    "needs_text",
    "run_diagnosers",
]


def _unknown(name: str) -> WorkbenchError:
    return WorkbenchError(None, f"unknown diagnoser {name!r} (known: {', '.join(REGISTRY)})")


def build(
    name: str, section: str, settings: Settings, record: TestRecord | None = None
) -> Diagnoser[Any]:
    """A fresh diagnoser ``name`` on branch ``section`` with its settings; given the
    ``record`` it will run on, its arming window ends ``end_margin_s`` before the record's
    end (archived tests end with a shutdown)."""
    try:
        cls = REGISTRY[name]
    except KeyError:
        raise _unknown(name) from None
    general = settings.general
    if record is not None and record.n_samples:
        general = general.for_record(float(record.t[-1]))
    return cls(section, settings.get(name, section), general)


def _requested(
    sections: Iterable[str] | None, diagnosers: Iterable[str] | None, settings: Settings | None
) -> tuple[list[str], list[str]]:
    if diagnosers is not None:
        names = list(diagnosers)
    else:
        names = list(settings.diagnosers if settings is not None else default_names())
    secs = list(SECTIONS) if sections is None else list(sections)
    for name in names:
        if name not in REGISTRY:
            raise _unknown(name)
    for sec in secs:
        if sec not in SECTIONS:
            raise WorkbenchError(None, f"unknown section {sec!r} (known: {', '.join(SECTIONS)})")
    return names, secs


def needs_text(names: Iterable[str] | None = None) -> str:
    """The channels each diagnoser needs, for messages: ``"PI: <branch>.Q, .P1, .P2; ..."``."""
    chosen = default_names() if names is None else tuple(names)
    parts = [
        f"{n}: {branch_channel('<branch>', REGISTRY[n].signals[0])}"
        + "".join(f", .{sig}" for sig in REGISTRY[n].signals[1:])
        for n in chosen
    ]
    return "; ".join(parts)


def missing_inputs(
    record: TestRecord,
    sections: Iterable[str] | None = None,
    diagnosers: Iterable[str] | None = None,
    settings: Settings | None = None,
) -> dict[str, tuple[str, ...]]:
    """``"<diagnoser>/<section>"`` -> the channels it needs that ``record`` lacks: the
    diagnosers :func:`run_diagnosers` skips on this record (default: the diagnosers
    ``settings`` enables, or the default set)."""
    names, secs = _requested(sections, diagnosers, settings)
    out = {}
    for name in names:
        for sec in secs:
            lacking = REGISTRY[name].lacking(sec, record)
            if lacking:
                out[f"{name}/{sec}"] = lacking
    return out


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
    on whatever channels are present). ``workers``: threads (default: one per core; the
    kernels release the GIL); ``1`` runs everything in the calling thread."""
    settings = default_settings(record.sample_rate_hz) if settings is None else settings
    names, secs = _requested(sections, diagnosers, settings)
    jobs = [
        build(name, sec, settings, record)
        for name in names
        for sec in secs
        if not REGISTRY[name].lacking(sec, record)
    ]
    if workers is None:
        workers = min(len(jobs), os.cpu_count() or 1)
    if workers <= 1 or len(jobs) <= 1:
        return [d.run(record) for d in jobs]
    # the compiled loops release the GIL: branches run in parallel threads
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda d: d.run(record), jobs))
