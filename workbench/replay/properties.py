"""Recording properties: campaign, tests, settings and provenance of a replay.

Properties appear in the viewer's recording panel and come back from queries under
``/__properties/<name>``. Each settings run and each test gets its own property name (with the
same name, merged files would keep only one value).
"""

from __future__ import annotations

import functools
import subprocess
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import rerun as rr

from workbench.record import TestRecord
from workbench.replay import layout
from workbench.sources import DEFAULTS_LABEL
from workbench.vocabulary import fault_text, nominal_text

__all__ = [
    "provenance",
    "git_revision",
    "log_campaign",
    "log_test",
    "log_settings",
    "capability_lines",
    "log_provenance",
    "UNCALIBRATED",
]

#: Where the settings came from when there was nothing to calibrate them on.
UNCALIBRATED = DEFAULTS_LABEL


@functools.cache
def git_revision(folder: str | None = None) -> str:
    """The git revision of the workbench source (``+dirty`` if modified), or ``"unknown"``."""
    where = Path(folder) if folder else Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(where), "rev-parse", "--short=12", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            [
                "git",
                "-C",
                str(where),
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                "workbench",
            ],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev + ("+dirty" if dirty else "") if rev else "unknown"


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def provenance(settings_hashes: Mapping[str, str]) -> dict[str, str]:
    """Workbench version, git revision, Rerun version and the hash of each settings run."""
    out = {
        "workbench_version": _version("workbench"),
        "git_revision": git_revision(),
        "rerun_version": rr.__version__,
    }
    out.update({f"settings_hash_{label}": h for label, h in settings_hashes.items()})
    return out


def _clean(values: Mapping[str, object]) -> dict[str, Any]:
    """AnyValues accepts str, int, float and bool; everything else is shown as text."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        if value is None:
            continue
        out[key] = value if isinstance(value, str | int | float | bool) else str(value)
    return out


def log_campaign(rec: rr.RecordingStream, values: Mapping[str, object]) -> None:
    rec.send_property("campaign", rr.AnyValues(**_clean(values)))


def log_test(rec: rr.RecordingStream, record: TestRecord, file: str = "") -> None:
    """Property ``test_<id>``: file, ignition, annotation, operating point and faults."""
    m = record.meta
    op = m.operating_point
    values: dict[str, object] = {
        "test_id": m.test_id,
        "file": file,
        "ignition_s": m.ignition_s,
        "nominal": nominal_text(m.nominal),
        "pc_bar": op.pc_bar if op else None,
        "mr": op.mr if op else None,
        "duration_s": record.duration_s,
        "sample_rate_hz": record.sample_rate_hz,
        "faults": "; ".join(fault_text(f, sign=True, details=True) for f in m.faults) or "none",
    }
    rec.send_property(f"test_{layout.part(m.test_id or 'test')}", rr.AnyValues(**_clean(values)))


def capability_lines(text: str) -> tuple[str, str]:
    """What a settings file's header says its diagnosers can detect (the ``# capability:``
    lines ``workbench calibrate`` writes) and its warnings (``# warning:``), each as one text
    with a line per diagnoser and branch (``""`` when the file has none)."""
    from workbench.diag.settings import header_lines

    caps, warns = [], []
    for body in header_lines(text):
        if body.startswith("capability: "):
            caps.append(body.removeprefix("capability: "))
        elif body.startswith("warning: "):
            warns.append(body.removeprefix("warning: "))
    return "\n".join(caps), "\n".join(warns)


def log_settings(rec: rr.RecordingStream, label: str, source: str, digest: str, text: str) -> None:
    """Property ``settings_<label>`` (source, hash and, from a calibrated file's header, what
    its diagnosers can detect and the warnings) and the full settings TOML as a static
    document; default settings used for want of a nominal test are flagged
    ``calibrated = false``."""
    caps, warns = capability_lines(text)
    values: dict[str, object] = {"source": source, "hash": digest, "capability": caps or None}
    values["warnings"] = warns or None
    if source == UNCALIBRATED:
        values["calibrated"] = False
    rec.send_property(f"settings_{layout.part(label)}", rr.AnyValues(**_clean(values)))
    rec.log(
        f"/settings/{layout.part(label)}",
        rr.TextDocument(
            f"# Settings {label}: {source}\n\nhash `{digest}`\n\n```toml\n{text}\n```",
            media_type=rr.MediaType.MARKDOWN,
        ),
        static=True,
    )


def log_provenance(rec: rr.RecordingStream, settings_hashes: Mapping[str, str]) -> None:
    rec.send_property("provenance", rr.AnyValues(**_clean(provenance(settings_hashes))))
