"""Unit conversion to SI on load."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pint
import pytest

from workbench.errors import WorkbenchError
from workbench.io import read_test_file
from workbench.units import (
    DISPLAY_UNITS,
    SI_SPELLINGS,
    affine,
    check_unit,
    si_of,
    to_display,
    to_si,
)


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


# --- SI files cost nothing: no pint unless a unit must be parsed ---------------------------------

ROOT = Path(__file__).resolve().parents[2]
DEMO_TEST = ROOT / "campaigns" / "campaign_2014" / "T01.mcap"


def _fresh_python(code: str) -> str:
    """Run ``code`` in a fresh interpreter importing this checkout; its standard output."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_reading_si_files_does_not_import_pint(tmp_path: Path) -> None:
    csv = tmp_path / "T.csv"
    csv.write_text(
        "t [s],V2.P1 [Pa],V2.T_in [K],V2.Q [kg/s],chamber.MR [1],chamber.Pc [ Pa ],GOX.P\n"
        "0,45e5,288.15,1.2,4.5,30e5,80e5\n0.001,46e5,289.15,1.3,4.6,31e5,81e5\n"
    )
    out = _fresh_python(
        "import sys\n"
        "from workbench.io import read_test_file\n"
        f"a = read_test_file({str(DEMO_TEST)!r})\n"
        f"b = read_test_file({str(csv)!r})\n"
        "print(len(a.channels), b.channels, b['V2.P1'].tolist(), 'pint' in sys.modules)\n"
    )
    assert out.split()[-1] == "False", out
    assert "[4500000.0, 4600000.0]" in out


def test_non_si_units_convert_as_pint_says_with_one_registry(tmp_path: Path) -> None:
    csv = tmp_path / "T.csv"
    csv.write_text(
        "t [ms],V2.P1 [bar],V2.P2 [psig],V2.T_in [degC],V2.Q [g/s],V3.Q [L/min]\n"
        "0,45,10,15,1200,60\n1,46,11,16,1300,61\n"
    )
    out = _fresh_python(
        "import json, sys\n"
        "from workbench import units\n"
        "from workbench.io import read_test_file\n"
        f"r = read_test_file({str(csv)!r})\n"
        f"read_test_file({str(csv)!r})\n"
        "units.check_unit('kPa gauge', 'Pa', channel='x', path=None)\n"
        "print(json.dumps({'t': r.t.tolist(), **{c: r[c].tolist() for c in r.channels},\n"
        "    'pint': 'pint' in sys.modules, 'built': units._registry.cache_info().misses}))\n"
    )
    got = json.loads(out)
    assert got["pint"] is True and got["built"] == 1  # the registry is built once
    ureg = pint.UnitRegistry()
    expect = {
        "t": [0.0, float(ureg.Quantity(1.0, "ms").to("s").magnitude)],
        "V2.P1": [float(ureg.Quantity(v, "bar").to("Pa").magnitude) for v in (45.0, 46.0)],
        "V2.P2": [
            float(ureg.Quantity(v, "psi").to("Pa").magnitude) + 101325.0 for v in (10.0, 11.0)
        ],
        "V2.T_in": [float(ureg.Quantity(v, "degC").to("K").magnitude) for v in (15.0, 16.0)],
        "V2.Q": [float(ureg.Quantity(v, "g/s").to("kg/s").magnitude) for v in (1200.0, 1300.0)],
        "V3.Q": [
            float(ureg.Quantity(v, "L/min").to("m^3/s").magnitude) * 999.1 for v in (60.0, 61.0)
        ],
    }
    for name, values in expect.items():
        assert np.allclose(got[name], values, rtol=1e-15, atol=0), name


@pytest.mark.parametrize("unit", ["Pa", "K", "kg/s", "s", "1", "-", " Pa "])
def test_si_units_are_taken_as_they_are(unit: str) -> None:
    si = SI_SPELLINGS[unit.strip()]
    values = np.array([1.5, -2.0, np.nan], dtype=np.float32)
    for target in (si, None):
        out = to_si(values, unit, target, channel="x", path=None)
        assert out.dtype == np.float64 and np.array_equal(out, values, equal_nan=True)
    assert affine(unit, si) == (1.0, 0.0)
    assert si_of(unit) == si
    check_unit(unit, si, channel="x", path=None)


def test_an_si_unit_on_a_channel_of_another_dimension_is_the_same_error() -> None:
    with pytest.raises(
        WorkbenchError,
        match=r"unit 'Pa' is not a unit of 'K' \(expected dimension: temperature; 'Pa' is \[mass\]",
    ):
        check_unit("Pa", "K", channel="V2.T_in", path="c.toml")
    with pytest.raises(WorkbenchError, match="'kg/s' is not a unit of 'Pa'"):
        to_si(np.array([1.0]), "kg/s", "Pa", channel="V2.P1", path="T.csv")


@pytest.mark.parametrize("si", ["Pa", "K", "kg/s"])
def test_display_factors_are_pints(si: str) -> None:
    ureg = pint.UnitRegistry()
    pair = ureg.Quantity(np.array([0.0, 1.0]), ureg.Unit(si)).to(DISPLAY_UNITS[si]).magnitude
    values = np.array([0.0, 1.0, 45e5, 288.15, 1.2])
    shown, _ = to_display(si, values)
    assert np.array_equal(shown, values * float(pair[1] - pair[0]) + float(pair[0]))
