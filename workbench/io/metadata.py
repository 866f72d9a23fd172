"""Test metadata embedded in files (MCAP, Parquet, TDMS) as JSON text.

Every self-describing format stores the same fields, one JSON value per key, so a lone test file
carries its campaign, test id, ignition time, operating point, nominal flag, ground-truth faults
and channel units. Fault onsets are stored in test time (seconds after ignition), as in
:class:`~workbench.record.Fault`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from workbench.channels import si_unit
from workbench.errors import WorkbenchError
from workbench.record import Fault, OperatingPoint, TestMeta

__all__ = ["META_KEYS", "meta_to_fields", "meta_from_fields", "si_units_of"]

#: Keys of the embedded metadata, each holding one JSON value.
META_KEYS: tuple[str, ...] = (
    "campaign",
    "test_id",
    "ignition_s",
    "nominal",
    "operating_point",
    "faults",
    "extra",
    "units",
)


def si_units_of(channels: tuple[str, ...]) -> dict[str, str]:
    """The SI unit of every contract channel among ``channels`` (others have none)."""
    return {c: u for c in channels if (u := si_unit(c)) is not None}


def _fault_dict(f: Fault) -> dict[str, Any]:
    return {
        "kind": f.kind,
        "section": f.section,
        "onset_s": f.onset_s,
        "transient_s": f.transient_s,
        "intensity": f.intensity,
        "channel": f.channel,
    }


def _plain(value: Any) -> Any:
    """JSON fallback for numpy scalars and arrays (``np.int64(3)`` -> ``3``)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def meta_to_fields(meta: TestMeta, units: Mapping[str, str]) -> dict[str, str]:
    """``meta`` and the channel ``units`` as ``{key: JSON text}`` (keys :data:`META_KEYS`)."""
    op = meta.operating_point
    try:
        extra = json.dumps(dict(meta.extra), sort_keys=True, default=_plain)
    except TypeError as e:
        raise ValueError(f"TestMeta.extra must be JSON-serialisable: {e}") from None
    return {
        "campaign": json.dumps(meta.campaign),
        "test_id": json.dumps(meta.test_id),
        "ignition_s": json.dumps(meta.ignition_s),
        "nominal": json.dumps(meta.nominal),
        "operating_point": json.dumps(None if op is None else {"pc_bar": op.pc_bar, "mr": op.mr}),
        "faults": json.dumps([_fault_dict(f) for f in meta.faults]),
        "extra": extra,
        "units": json.dumps(dict(units), sort_keys=True),
    }


def meta_from_fields(
    fields: Mapping[str, str], path: Path
) -> tuple[TestMeta | None, dict[str, str]]:
    """Inverse of :func:`meta_to_fields`: ``(meta, units)``; ``(None, {})`` without metadata.

    Malformed metadata is an error naming the file.
    """
    if not any(k in fields for k in META_KEYS):
        return None, {}
    try:
        raw = {k: json.loads(fields[k]) for k in META_KEYS if k in fields}
        op = raw.get("operating_point")
        meta = TestMeta(
            campaign=str(raw.get("campaign", "")),
            test_id=str(raw.get("test_id", "")),
            ignition_s=float(raw.get("ignition_s", 0.0)),
            nominal=None if raw.get("nominal") is None else bool(raw["nominal"]),
            operating_point=None
            if op is None
            else OperatingPoint(pc_bar=float(op["pc_bar"]), mr=float(op["mr"])),
            faults=tuple(
                Fault(
                    kind=str(f["kind"]),
                    section=str(f["section"]),
                    onset_s=float(f["onset_s"]),
                    transient_s=float(f["transient_s"]),
                    intensity=float(f["intensity"]),
                    channel=None if f.get("channel") is None else str(f["channel"]),
                )
                for f in raw.get("faults", [])
            ),
            extra=MappingProxyType(dict(raw.get("extra", {}))),
        )
        units = {str(k): str(v) for k, v in dict(raw.get("units", {})).items()}
    except (ValueError, TypeError, KeyError, AttributeError) as e:
        raise WorkbenchError(path, f"malformed embedded test metadata ({e})") from None
    return meta, units
