"""CSV test files: column ``t`` in seconds, then one column a channel.

A header cell may give the column's unit in brackets, ``V2.P1 [bar]``; values are converted to
SI on load (:func:`workbench.units.to_si`). The time column may be ``t``, ``t [s]`` or
``t [ms]``. Empty cells (and ``nan``) are missing samples. Written files carry SI units in the
header (``V2.P1 [Pa]``), the time stamps as the shortest text that round-trips the float64, and
the sample values as the shortest text that round-trips their float32 (the library's precision
decision, ``docs/formats.md``); sample values are read at float32 precision too, so a written
file reads back bit-exact. CSV carries no test metadata: it comes from ``campaign.toml``.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from workbench.errors import WorkbenchError
from workbench.io import FileContent
from workbench.io.metadata import si_units_of
from workbench.record import TestRecord
from workbench.units import UNITS

__all__ = ["ADAPTER", "CsvAdapter", "parse_header_cell"]

_CELL = re.compile(r"^\s*(?P<name>.*?)\s*(?:\[(?P<unit>[^\]]*)\])?\s*$")


def parse_header_cell(cell: str) -> tuple[str, str | None]:
    """``"V2.P1 [bar]"`` -> ``("V2.P1", "bar")``; ``"V2.P1"`` -> ``("V2.P1", None)``."""
    m = _CELL.match(cell)
    assert m is not None  # the pattern matches any string
    unit = m.group("unit")
    return m.group("name"), (unit.strip() if unit is not None else None)


class CsvAdapter:
    """Reads and writes the CSV layout described in the module docstring."""

    name = "csv"
    extensions = (".csv",)
    writable = True

    def read(self, path: Path) -> FileContent:
        import pyarrow as pa
        import pyarrow.csv as pacsv

        header = _read_header(path)
        parsed = [parse_header_cell(c) for c in header]
        names = [n for n, _ in parsed]
        if not names or names[0] != "t":
            raise WorkbenchError(path, f"first column must be the time 't', not {header[0]!r}")
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise WorkbenchError(path, f"duplicate column {dup!r}")
        keys = [f"c{i}" for i in range(len(names))]
        try:
            table = pacsv.read_csv(
                path,
                read_options=pacsv.ReadOptions(column_names=keys, skip_rows=1),
                convert_options=pacsv.ConvertOptions(
                    # time in float64; samples parsed straight to float32 (precision decision)
                    column_types={
                        k: pa.float64() if i == 0 else pa.float32() for i, k in enumerate(keys)
                    },
                    null_values=["", "nan", "NaN", "NA"],
                    strings_can_be_null=True,
                ),
            )
        except (pa.ArrowInvalid, OSError) as e:
            raise WorkbenchError(
                path, f"truncated or corrupt CSV file ({_first_line(e)})"
            ) from None
        t = table.column(keys[0]).to_numpy(zero_copy_only=False).astype(np.float64)
        t_unit = parsed[0][1]
        if t_unit not in (None, "s", "ms"):
            raise WorkbenchError(path, f"unknown time unit {t_unit!r} (use s or ms)")
        if t_unit == "ms":
            t = t * 1e-3
        streams: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        units: dict[str, str] = {}
        for key, (name, unit) in zip(keys[1:], parsed[1:], strict=True):
            values = table.column(key).to_numpy(zero_copy_only=False)  # float32
            streams[name] = (t, values)
            if unit is not None:
                if unit not in UNITS:
                    raise WorkbenchError(
                        path, f"unknown unit {unit!r} in header of column {name!r}"
                    )
                units[name] = unit
        return FileContent(streams=streams, units=units, meta=None)

    def write(self, record: TestRecord, path: Path) -> None:
        import pyarrow as pa
        import pyarrow.csv as pacsv

        units = si_units_of(record.channels)
        header = ["t"] + [f"{c} [{units[c]}]" if c in units else c for c in record.channels]
        for cell, c in zip(header[1:], record.channels, strict=True):
            if c == "t" or parse_header_cell(cell)[0] != c or "," in c or '"' in c:
                raise ValueError(f"channel name {c!r} cannot be written to a CSV header")
        columns = [pa.array(record.file_time)]
        columns += [
            pa.array(record.data[k].astype(np.float32), from_pandas=True)  # NaN -> empty cell
            for k in range(len(record.channels))
        ]
        table = pa.Table.from_arrays(columns, names=[f"c{i}" for i in range(len(header))])
        with path.open("wb") as f:
            f.write((",".join(header) + "\n").encode("utf-8"))
            pacsv.write_csv(
                table,
                f,
                write_options=pacsv.WriteOptions(include_header=False, quoting_style="none"),
            )


def _read_header(path: Path) -> list[str]:
    try:
        with path.open("r", encoding="utf-8-sig", newline="") as f:  # tolerate a BOM
            first = f.readline()
    except UnicodeDecodeError:
        raise WorkbenchError(path, "not a text CSV file (not UTF-8)") from None
    if not first.strip():
        raise WorkbenchError(path, "empty CSV file (no header line)")
    return next(csv.reader([first]))


def _first_line(e: Exception) -> str:
    return str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__


ADAPTER = CsvAdapter()
