"""Run every diagnoser on every branch of a test."""

from __future__ import annotations

from collections.abc import Iterable

from workbench.channels import SECTIONS
from workbench.diag.base import Trace
from workbench.diag.kfp import KFP
from workbench.diag.kft import KFT
from workbench.diag.pi import PI
from workbench.diag.redlines import Redline
from workbench.diag.settings import Settings, default_settings
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

__all__ = ["DIAGNOSERS", "build", "run_diagnosers"]

#: Registry: diagnoser name -> class (constructor ``(section, settings, general)``).
DIAGNOSERS: dict[str, type] = {"PI": PI, "KF-P": KFP, "KF-T": KFT, "redline": Redline}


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
    return cls(section, settings.get(name, section), general)  # type: ignore[no-any-return]


def run_diagnosers(
    record: TestRecord,
    settings: Settings | None = None,
    sections: Iterable[str] | None = None,
    diagnosers: Iterable[str] | None = None,
) -> list[Trace]:
    """Every requested diagnoser on every requested branch (default: all of both), as a list
    of :class:`Trace` ordered by diagnoser then section. A branch whose channels a
    diagnoser needs are absent from the record is skipped for that diagnoser (redlines run on
    whatever channels are present)."""
    settings = default_settings(record.sample_rate_hz) if settings is None else settings
    names = list(DIAGNOSERS) if diagnosers is None else list(diagnosers)
    secs = list(SECTIONS) if sections is None else list(sections)
    for sec in secs:
        if sec not in SECTIONS:
            raise WorkbenchError(None, f"unknown section {sec!r} (known: {', '.join(SECTIONS)})")
    traces: list[Trace] = []
    for name in names:
        for sec in secs:
            d = build(name, sec, settings, record)
            needed = d.channels if name != "redline" else ()
            if name == "redline" and not any(c in record for c in d.channels):
                continue
            if any(c not in record for c in needed):
                continue
            traces.append(d.run(record))
    return traces
