"""Diagnoser results out: ``diagnose --out`` as Parquet, CSV or MCAP, measurements alongside.

Every format holds one row per sample of every test: ``test``, ``t`` (test time [s]), the
measured channels (SI units) and every diagnoser output column ``<diagnoser>/<section>.<field>``
(:func:`workbench.diag.output.traces_columns`). Units:

- an estimate is in its diagnoser's ``estimate_unit`` (KF-P ``Pa``, KF-T ``K``, PI its
  parameter's unit), its residual likewise, its variance in that unit squared;
  normalised residuals, CUSUM sums ``s1``/``s2``, flags and status are dimensionless (``1``);
- measured channels in their SI unit.

Formats (by the extension of ``--out``):

- **Parquet** (``.parquet``, ``.pq``): units as each field's metadata (``unit``), the settings
  and their hash in the schema metadata (``workbench.settings``, ``workbench.settings_hash``);
- **CSV** (``.csv``): units in the header, ``KF-P/V2.estimate [Pa]``;
- **MCAP** (``.mcap``): the per-sample layout of :mod:`workbench.io.mcap_format`, one topic per
  test and section (``/<test>/V2`` with the measured ``P1``… and ``KF_P_estimate``…), so
  Foxglove, PlotJuggler and ``rerun mcap convert`` plot measurements and diagnoser outputs
  together; the settings in a metadata record ``workbench.settings``.

Outputs are atomic.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from workbench.channels import si_unit
from workbench.errors import WorkbenchError
from workbench.io.atomic import atomic_output
from workbench.record import TestRecord

if TYPE_CHECKING:
    from workbench.sources import Source

__all__ = [
    "RESULT_FORMATS",
    "result_columns",
    "column_unit",
    "check_result_path",
    "write_results",
    "write_diagnose_out",
]

RESULT_FORMATS = {".parquet": "parquet", ".pq": "parquet", ".csv": "csv", ".mcap": "mcap"}
_DIMENSIONLESS = ("normalised", "s1", "s2", "flag", "status")


def _estimate_units() -> dict[str, str]:
    from workbench.diag.registry import REGISTRY

    return {name: str(getattr(cls, "estimate_unit", "")) for name, cls in REGISTRY.items()}


def column_unit(column: str, estimate_units: dict[str, str] | None = None) -> str:
    """Unit of a result column (``""`` when it has none): a channel's SI unit, or a diagnoser
    output's by the rules of the module docstring."""
    if column == "t":
        return "s"
    unit = si_unit(column)
    if unit is not None:
        return unit
    diagnoser, slash, rest = column.partition("/")
    field = rest.partition(".")[2]
    if not slash or not field:
        return ""
    if field in _DIMENSIONLESS or field.startswith("trip."):
        return "1"
    base = (estimate_units if estimate_units is not None else _estimate_units()).get(diagnoser, "")
    if field in ("estimate", "residual"):
        return base
    if field == "variance" and base:
        return f"({base})^2" if " " in base else f"{base}^2"
    return ""


def result_columns(
    tables: Sequence[dict[str, np.ndarray]], load: Callable[[str], TestRecord | None]
) -> list[dict[str, np.ndarray]]:
    """Each test's output columns with its measured channels inserted after ``t``.

    ``load(test_id)`` gives the test's record (``None``: no measurements); a record whose time
    base differs from the outputs' is an error (they are sample-aligned by construction).
    """
    out = []
    for cols in tables:
        test = str(cols["test"][0]) if len(cols["test"]) else ""
        record = load(test) if test else None
        merged: dict[str, np.ndarray] = {"test": cols["test"], "t": cols["t"]}
        if record is not None:
            if record.t.shape != cols["t"].shape or not np.array_equal(record.t, cols["t"]):
                raise WorkbenchError(
                    None, f"test {test!r}: outputs and measurements differ in time"
                )
            for k, name in enumerate(record.channels):
                merged[name] = record.data[k]
        merged.update({k: v for k, v in cols.items() if k not in ("test", "t")})
        out.append(merged)
    return out


def check_result_path(path: str | Path) -> Path:
    """``path`` if its extension is a result format, else an error naming it."""
    path = Path(path)
    if path.suffix.lower() not in RESULT_FORMATS:
        known = ", ".join(sorted(RESULT_FORMATS))
        raise WorkbenchError(path, f"unknown result format {path.suffix!r} (known: {known})")
    return path


def write_results(
    path: str | Path,
    tables: Sequence[dict[str, np.ndarray]],
    *,
    settings_text: str,
    settings_hash: str,
) -> Path:
    """Write result ``tables`` (from :func:`result_columns`) to ``path`` by its extension."""
    path = check_result_path(path)
    fmt = RESULT_FORMATS[path.suffix.lower()]
    units = _estimate_units()
    writer = {"parquet": _parquet, "csv": _csv, "mcap": _mcap}[fmt]
    with atomic_output(path) as tmp:
        writer(tmp, list(tables), units, settings_text, settings_hash)
    return path


def _table(tables: list[dict[str, np.ndarray]], estimate_units: dict[str, str]) -> object:
    import pyarrow as pa

    parts = [pa.table({k: pa.array(v) for k, v in cols.items()}) for cols in tables]
    table = pa.concat_tables(parts, promote_options="default") if parts else pa.table({})
    fields = []
    for f in table.schema:
        unit = column_unit(f.name, estimate_units)
        fields.append(f.with_metadata({"unit": unit}) if unit else f)
    return table.cast(pa.schema(fields))


def _parquet(
    path: Path,
    tables: list[dict[str, np.ndarray]],
    estimate_units: dict[str, str],
    settings_text: str,
    settings_hash: str,
) -> None:
    import pyarrow.parquet as pq

    table = _table(tables, estimate_units)
    meta = {
        b"workbench.settings_hash": settings_hash.encode(),
        b"workbench.settings": settings_text.encode(),
    }
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})  # type: ignore[attr-defined]
    pq.write_table(table, path, compression="zstd")


def _csv(
    path: Path,
    tables: list[dict[str, np.ndarray]],
    estimate_units: dict[str, str],
    settings_text: str,
    settings_hash: str,
) -> None:
    import pyarrow as pa
    import pyarrow.csv as pacsv

    table = _table(tables, estimate_units)
    names = table.column_names  # type: ignore[attr-defined]
    header = [f"{n} [{u}]" if (u := column_unit(n, estimate_units)) else n for n in names]
    columns = []
    for name in names:
        col = table.column(name)  # type: ignore[attr-defined]
        if pa.types.is_boolean(col.type):
            col = col.cast(pa.int8())
        columns.append(col)
    out = pa.Table.from_arrays(columns, names=[f"c{i}" for i in range(len(names))])
    with path.open("wb") as f:
        f.write((",".join(_quote(h) for h in header) + "\n").encode("utf-8"))
        pacsv.write_csv(out, f, write_options=pacsv.WriteOptions(include_header=False))


def _quote(cell: str) -> str:
    return '"' + cell.replace('"', '""') + '"' if any(c in cell for c in ',"\n') else cell


def _mcap(
    path: Path,
    tables: list[dict[str, np.ndarray]],
    estimate_units: dict[str, str],
    settings_text: str,
    settings_hash: str,
) -> None:
    from mcap.writer import CompressionType, Writer

    from workbench.io.mcap_schema import (
        SAMPLES_PREFIX,
        SCHEMA_ENCODING,
        encode_samples,
        proto_ident,
        samples_schema,
    )

    with path.open("wb") as f:
        writer = Writer(f, chunk_size=4 * 1024 * 1024, compression=CompressionType.ZSTD)
        writer.start(profile="", library="workbench")
        t_offset = min((float(c["t"][0]) for c in tables if len(c["t"])), default=0.0)
        for cols in tables:
            if not len(cols["t"]):
                continue
            test = proto_ident(str(cols["test"][0]))
            t = np.asarray(cols["t"], dtype=np.float64)
            ns = np.round((t - min(t_offset, 0.0)) * 1e9).astype(np.int64)
            for section, members in _sections(cols).items():
                fields = [field for field, _ in members]
                schema_id = writer.register_schema(
                    name=f"{SAMPLES_PREFIX}{section}",
                    encoding=SCHEMA_ENCODING,
                    data=samples_schema(section, fields),
                )
                channel_id = writer.register_channel(
                    topic=f"/{test}/{section}",
                    message_encoding=SCHEMA_ENCODING,
                    schema_id=schema_id,
                    metadata={
                        "layout": "samples",
                        "fields": json.dumps({fl: col for fl, col in members}),
                        "units": json.dumps(
                            {
                                col: u
                                for _, col in members
                                if (u := column_unit(col, estimate_units))
                            }
                        ),
                    },
                )
                values = np.array([np.asarray(cols[col], dtype=np.float32) for _, col in members])
                rows = encode_samples(t, values)
                for i in range(rows.shape[0]):
                    writer.add_message(
                        channel_id,
                        log_time=int(ns[i]),
                        publish_time=int(ns[i]),
                        data=rows[i].tobytes(),
                        sequence=i,
                    )
        writer.add_metadata(
            "workbench.settings", {"settings": settings_text, "settings_hash": settings_hash}
        )
        writer.finish()  # type: ignore[no-untyped-call]


def _sections(cols: dict[str, np.ndarray]) -> dict[str, list[tuple[str, str]]]:
    """``section -> [(field, column)]``: ``V2.P1`` -> (``V2``, ``P1``); ``KF-P/V2.estimate``
    -> (``V2``, ``KF_P_estimate``); redline and other columns by the section after ``/``."""
    from workbench.io.mcap_schema import proto_ident

    out: dict[str, list[tuple[str, str]]] = {}
    for column, values in cols.items():
        if column in ("test", "t") or np.asarray(values).dtype.kind not in "biuf":
            continue
        key, _, signal = column.partition(".")
        if "/" in key:
            diagnoser, _, section = key.partition("/")
            field = proto_ident(f"{diagnoser}_{signal}")
        else:
            section, field = key, proto_ident(signal or key)
        members = out.setdefault(proto_ident(section), [])
        while field == "t_s" or any(field == f for f, _ in members):
            field += "_"
        members.append((field, column))
    return out


def write_diagnose_out(out: str | Path, source: Source, result: object) -> Path:
    """``diagnose --out``: the outputs of ``result`` (a :class:`workbench.diag.diagnose.
    DiagnoseResult` of ``source``, a campaign folder or a test file) with the measured channels
    of each test, written to ``out`` by its extension."""
    from workbench.diag.settings import settings_text

    out = check_result_path(out)
    tests = {t.id: t for t in source.tests}
    if source.folder:

        def load(test_id: str) -> TestRecord | None:
            return tests[test_id].load() if test_id in tests else None
    else:
        record = source.tests[0].load()

        def load(test_id: str) -> TestRecord | None:
            return record

    tables = result_columns(result.tables, load)  # type: ignore[attr-defined]
    return write_results(
        out,
        tables,
        settings_text=settings_text(result.settings),  # type: ignore[attr-defined]
        settings_hash=str(result.settings_hash),  # type: ignore[attr-defined]
    )
