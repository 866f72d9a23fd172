"""Unit conversion to SI on load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.io import read_test_file
from workbench.units import check_unit, to_si


@pytest.mark.parametrize(
    ("unit", "si", "value", "expected"),
    [
        ("bar", "Pa", 45.0, 45.0e5),
        ("kPa", "Pa", 1.0, 1.0e3),
        ("MPa", "Pa", 3.0, 3.0e6),
        ("psi", "Pa", 1.0, 6894.757293168361),
        ("degC", "K", 15.0, 288.15),
        ("g/s", "kg/s", 1200.0, 1.2),
        ("ms", "s", 10.0, 0.01),
        ("Pa", "Pa", 7.0, 7.0),
    ],
)
def test_to_si(unit: str, si: str, value: float, expected: float) -> None:
    out = to_si(np.array([value]), unit, si, channel="x", path=None)
    assert np.isclose(out[0], expected, rtol=1e-15)


def test_unknown_and_wrong_kind_units_are_errors() -> None:
    with pytest.raises(WorkbenchError, match="unknown unit 'barz'"):
        check_unit("barz", "Pa", channel="V2.P1", path="c.toml")
    with pytest.raises(WorkbenchError, match="'degC' is not a unit of 'Pa'"):
        check_unit("degC", "Pa", channel="V2.P1", path="c.toml")


def test_csv_header_units_convert_and_time_in_ms(tmp_path: Path) -> None:
    path = tmp_path / "T.csv"
    path.write_text("t [ms],V2.P1 [bar],V2.T_in [degC],V2.Q [g/s]\n0,45,15,1200\n1,46,16,1300\n")
    rec = read_test_file(path)
    assert np.allclose(rec.t, [0.0, 0.001])
    assert np.allclose(rec["V2.P1"], [45e5, 46e5])
    assert np.allclose(rec["V2.T_in"], [288.15, 289.15])
    assert np.allclose(rec["V2.Q"], [1.2, 1.3])


def test_spreadsheet_csv_with_bom_crlf_and_spaces(tmp_path: Path) -> None:
    path = tmp_path / "T.csv"
    path.write_bytes("\ufefft, V2.P1 [bar]\r\n0,45\r\n0.001,46\r\n".encode())
    rec = read_test_file(path)
    assert rec.channels == ("V2.P1",)
    assert np.allclose(rec["V2.P1"], [45e5, 46e5])


def test_parquet_written_by_pandas_reads_with_or_without_an_index(tmp_path: Path) -> None:
    import pandas as pd

    frame = pd.DataFrame({"t": [0.0, 0.1, 0.2], "V2.P1": [1.0, 2.0, 3.0]})
    frame.set_index("t").to_parquet(tmp_path / "a.parquet")  # t stored as the index
    frame.set_axis([7, 8, 9]).to_parquet(tmp_path / "b.parquet")  # __index_level_0__
    frame.to_parquet(tmp_path / "c.parquet")  # range index, not stored
    for name in ("a", "b", "c"):
        rec = read_test_file(tmp_path / f"{name}.parquet")
        assert rec.channels == ("V2.P1",), name
        assert np.array_equal(rec.t, [0.0, 0.1, 0.2]) and np.array_equal(rec["V2.P1"], [1, 2, 3])
