"""Run every diagnoser on every branch of a test."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.base import Trace
from workbench.diag.kfp import KFP
from workbench.diag.kft import KFT
from workbench.diag.pi import PI
from workbench.diag.redlines import Redline
from workbench.diag.settings import Settings, default_settings
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

__all__ = [
    "DIAGNOSERS",
    "DiagnoseResult",
    "build",
    "diagnose_path",
    "missing_inputs",
    "run_diagnosers",
]

#: Registry: diagnoser name -> class (constructor ``(section, settings, general)``).
DIAGNOSERS: dict[str, type[PI | KFP | KFT | Redline]] = {
    "PI": PI,
    "KF-P": KFP,
    "KF-T": KFT,
    "redline": Redline,
}


def build(
    name: str, section: str, settings: Settings, record: TestRecord | None = None
) -> PI | KFP | KFT | Redline:
    """A fresh diagnoser ``name`` on branch ``section`` with its settings; given the
    ``record`` it will run on, its arming window ends ``end_margin_s`` before the record's
    end (archived tests end with a shutdown)."""
    try:
        cls = DIAGNOSERS[name]
    except KeyError:
        raise WorkbenchError(
            None, f"unknown diagnoser {name!r} (known: {', '.join(DIAGNOSERS)})"
        ) from None
    general = settings.general
    if record is not None and record.n_samples:
        general = general.for_record(float(record.t[-1]))
    return cls(section, settings.get(name, section), general)


def _lacking(name: str, section: str, record: TestRecord) -> tuple[str, ...]:
    """Channels diagnoser ``name`` needs on ``section`` that ``record`` lacks; () when it can
    run (a redline runs on whatever of its channels are present, so it lacks something only
    when all are absent)."""
    channels = [branch_channel(section, sig) for sig in DIAGNOSERS[name].signals]
    absent = tuple(c for c in channels if c not in record)
    if name == "redline" and len(absent) < len(channels):
        return ()
    return absent


def _requested(
    sections: Iterable[str] | None, diagnosers: Iterable[str] | None
) -> tuple[list[str], list[str]]:
    names = list(DIAGNOSERS) if diagnosers is None else list(diagnosers)
    secs = list(SECTIONS) if sections is None else list(sections)
    for name in names:
        if name not in DIAGNOSERS:
            raise WorkbenchError(
                None, f"unknown diagnoser {name!r} (known: {', '.join(DIAGNOSERS)})"
            )
    for sec in secs:
        if sec not in SECTIONS:
            raise WorkbenchError(None, f"unknown section {sec!r} (known: {', '.join(SECTIONS)})")
    return names, secs


def missing_inputs(
    record: TestRecord,
    sections: Iterable[str] | None = None,
    diagnosers: Iterable[str] | None = None,
) -> dict[str, tuple[str, ...]]:
    """``"<diagnoser>/<section>"`` -> the channels it needs that ``record`` lacks: the
    diagnosers :func:`run_diagnosers` skips on this record."""
    names, secs = _requested(sections, diagnosers)
    out = {}
    for name in names:
        for sec in secs:
            lacking = _lacking(name, sec, record)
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
    """Every requested diagnoser on every requested branch (default: all of both), as a list
    of :class:`Trace` ordered by diagnoser then section. A branch whose channels a
    diagnoser needs are absent from the record is skipped for that diagnoser (redlines run on
    whatever channels are present). ``workers``: threads (default: one per core; the
    kernels release the GIL); ``1`` runs everything in the calling thread."""
    settings = default_settings(record.sample_rate_hz) if settings is None else settings
    names, secs = _requested(sections, diagnosers)
    jobs = [
        build(name, sec, settings, record)
        for name in names
        for sec in secs
        if not _lacking(name, sec, record)
    ]
    if workers is None:
        workers = min(len(jobs), os.cpu_count() or 1)
    if workers <= 1 or len(jobs) <= 1:
        return [d.run(record) for d in jobs]
    # the compiled loops release the GIL: branches run in parallel threads
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda d: d.run(record), jobs))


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
    from workbench.diag.calibrate import calibrate_on_nominal
    from workbench.diag.settings import load_settings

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
    from workbench.diag.output import summary_rows, traces_columns
    from workbench.diag.sensor import sensor_pass, sensor_settings_for
    from workbench.diag.settings import settings_hash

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
                "(PI and KF-P: <branch>.P1, .P2, .Q; KF-T: .Q, .T_in, .T_wall, .T_out); "
                "check the names or the campaign's [tags] mapping",
            )
        result.skipped.append((test_id, missing_inputs(record)))
        checks, verdict = sensor_pass(record, settings, sensor, traces)
        traces = [*traces, *checks]
        result.verdicts.append((test_id, verdict))
        result.summaries.append((test_id, summary_rows(traces)))
        result.tables.append(traces_columns(test_id, traces))
    return result
