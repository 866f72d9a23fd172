"""Reading a replay ``.rrd`` back with ``rerun.chunk.RrdReader`` (for checks and tests).

An entity may span several chunks; its rows are concatenated and sorted on ``test_time``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

__all__ = ["EntityData", "read_rrd", "read_properties", "has_blueprint", "recording_ids"]


@dataclass
class EntityData:
    """Temporal rows of one entity: timelines (int64; ``test_time`` in ns) and components."""

    path: str
    timelines: dict[str, np.ndarray] = field(default_factory=dict)
    components: dict[str, list[pa.Array]] = field(default_factory=dict)

    @property
    def rows(self) -> int:
        tt = self.timelines.get("test_time")
        return 0 if tt is None else int(tt.size)

    def values(self, component: str) -> np.ndarray:
        """One component flattened per row: shape (rows,) or (rows, k) for k values a row."""
        arrays = self.components[component]
        chunked = pa.chunked_array(arrays).combine_chunks()
        lengths = pc.list_value_length(chunked).to_numpy(zero_copy_only=False)
        flat = pc.list_flatten(chunked)
        out = flat.to_numpy(zero_copy_only=False)
        k = int(lengths.max()) if lengths.size else 1
        return out.reshape(-1, k) if k > 1 else out

    def strings(self, component: str) -> list[str]:
        arrays = pa.chunked_array(self.components[component]).combine_chunks()
        return [str(x) for x in pc.list_flatten(arrays).to_pylist()]


def read_rrd(path: str | Path, content: str = "/**") -> dict[str, EntityData]:
    """Every non-static entity matching ``content`` -> its rows sorted on ``test_time``."""
    import rerun.chunk as ch

    reader = ch.RrdReader(str(path))
    out: dict[str, EntityData] = {}
    times: dict[str, dict[str, list[np.ndarray]]] = {}
    for chunk in reader.stream().filter(content=content, is_static=False).to_chunks():
        rb = chunk.to_record_batch()
        ent = out.setdefault(chunk.entity_path, EntityData(chunk.entity_path))
        parts = times.setdefault(chunk.entity_path, {})
        for name in rb.schema.names:
            column = rb.column(name)
            if name in ("test_time", "sample"):
                parts.setdefault(name, []).append(column.cast(pa.int64()).to_numpy())
            elif ":" in name:
                ent.components.setdefault(name, []).append(column)
    for path, ent in out.items():
        ent.timelines = {name: np.concatenate(v) for name, v in times[path].items()}
        if "test_time" in ent.timelines:
            order = np.argsort(ent.timelines["test_time"], kind="stable")
            if np.any(order != np.arange(order.size)):
                ent.timelines = {k: v[order] for k, v in ent.timelines.items()}
                ent.components = {
                    k: [pa.chunked_array(v).combine_chunks().take(pa.array(order))]
                    for k, v in ent.components.items()
                }
    return out


def read_properties(path: str | Path) -> dict[str, dict[str, object]]:
    """Recording properties: ``{"campaign": {"name": ..., ...}, ...}`` (last value wins)."""
    import rerun.chunk as ch

    reader = ch.RrdReader(str(path))
    props: dict[str, dict[str, object]] = {}
    for chunk in reader.stream().filter(content="/__properties/**").to_chunks():
        rb = chunk.to_record_batch()
        group = chunk.entity_path.removeprefix("/__properties").strip("/") or "recording"
        for name in rb.schema.names:
            if name.startswith("rerun."):
                continue
            field_name = name.split(":")[-1]
            values = pc.list_flatten(rb.column(name)).to_pylist()
            if values:
                props.setdefault(group, {})[field_name] = values[-1]
    return props


def has_blueprint(path: str | Path) -> bool:
    """True if the file carries a blueprint store."""
    import rerun.chunk as ch

    return bool(ch.RrdReader(str(path)).blueprints())


def recording_ids(path: str | Path) -> list[str]:
    import rerun.chunk as ch

    return [r.recording_id for r in ch.RrdReader(str(path)).recordings()]
