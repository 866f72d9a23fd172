"""Full diagnoser outputs as a table (one row per sample, one column per trace field) and
their Parquet file (written atomically, settings and their hash in the file metadata)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workbench.diag.base import Trace
from workbench.diag.settings import Settings, settings_hash, settings_text
from workbench.io.atomic import atomic_output

__all__ = ["traces_columns", "write_traces_parquet", "summary_rows"]

_FIELDS = ("estimate", "variance", "residual", "normalised", "s1", "s2", "flag", "status")


def traces_columns(test_id: str, traces: Sequence[Trace]) -> dict[str, np.ndarray]:
    """Columns ``test``, ``t`` [s], then ``<diagnoser>/<section>.<field>`` for every field
    of every trace (and ``.<extra>`` for its extra series)."""
    if not traces:
        return {"test": np.array([], dtype=object), "t": np.zeros(0)}
    t = traces[0].t
    cols: dict[str, Any] = {"test": np.full(t.size, test_id, dtype=object), "t": t}
    for tr in traces:
        for f in _FIELDS:
            cols[f"{tr.key}.{f}"] = np.asarray(getattr(tr, f))
        for name, series in tr.extra.items():
            cols[f"{tr.key}.{name}"] = np.asarray(series)
    return cols


def write_traces_parquet(
    path: str | Path, tables: Sequence[dict[str, np.ndarray]], settings: Settings
) -> Path:
    """One Parquet file with the rows of every test (columns missing in a test are null)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = [pa.table({k: pa.array(v) for k, v in cols.items()}) for cols in tables]
    table = pa.concat_tables(parts, promote_options="default") if parts else pa.table({})
    meta = {
        b"workbench.settings_hash": settings_hash(settings).encode(),
        b"workbench.settings": settings_text(settings).encode(),
    }
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
    path = Path(path)
    with atomic_output(path) as tmp:
        pq.write_table(table, tmp)
    return path


def summary_rows(traces: Sequence[Trace]) -> list[dict[str, Any]]:
    """Per trace: key, first alarm [s] (None), flagged share of the test (0..1), alarms
    (rising edges of the flag), expected false alarms per firing of the setting."""
    rows = []
    for tr in traces:
        f = tr.flag.astype(np.int8)
        rows.append(
            {
                "key": tr.key,
                "first_alarm_s": tr.first_alarm_s,
                "flagged_share": tr.flagged_share,
                "alarms": int(np.count_nonzero(np.diff(f, prepend=0) == 1)),
                "expected_false_alarms": tr.info.get("expected_false_alarms"),
            }
        )
    return rows
