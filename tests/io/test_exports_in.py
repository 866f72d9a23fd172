"""Bench exports as acquisition systems write them: CSV variants, MDF4, units by pint.

Every input file is built here by the test (CSV text, asammdf writer), never shipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.campaign import open_campaign
from workbench.cli.main import app
from workbench.errors import WorkbenchError
from workbench.io import read_test_file, write_test_file
from workbench.units import Conversion, to_display, to_si


def campaign(folder: Path, file: str, extra: str = "") -> Path:
    folder.mkdir(exist_ok=True)
    (folder / "campaign.toml").write_text(
        f'[campaign]\nname = "exports"\ndate = 2014-03-12\n{extra}\n'
        f'[[test]]\nid = "T1"\nfile = "{file}"\n',
        encoding="utf-8",
    )
    return folder


def test_french_locale_csv_with_a_state_column(tmp_path: Path) -> None:
    """``;`` delimiter, decimal comma, ``Zeit [ms]``, gauge bar, a text STATE column."""
    path = tmp_path / "T1.csv"
    path.write_text(
        "Zeit [ms];PT-M-01 [barg];TT-M-02 [°C];STATE;FT-M-03 [L/min]\n"
        "0;1,5;15,0;PREP;60\n10;1,75;15,5;PREP;61,5\n20;2;16;FIRING;63\n",
        encoding="utf-8",
    )
    campaign(
        tmp_path,
        "T1.csv",
        '[tags]\n"PT-M-01" = "M.P1"\n"TT-M-02" = "M.T_in"\n"FT-M-03" = "M.Q"\n'
        "[conversion]\nambient_pressure_pa = 100000.0\nwater_density_kg_m3 = 1000.0\n",
    )
    rec = open_campaign(tmp_path).load("T1")
    assert np.allclose(rec.t, [0.0, 0.01, 0.02])
    # absolute = gauge + declared ambient; float32 samples
    assert np.allclose(rec["M.P1"], [2.5e5, 2.75e5, 3.0e5], rtol=1e-7)
    assert np.allclose(rec["M.T_in"], [288.15, 288.65, 289.15])
    assert np.allclose(rec["M.Q"], np.array([60.0, 61.5, 63.0]) / 60.0, rtol=1e-7)  # L/min*rho
    assert list(rec.states["STATE"]) == ["PREP", "PREP", "FIRING"]
    shown = CliRunner().invoke(app, ["info", str(path)])
    assert shown.exit_code == 0 and "state STATE: PREP, FIRING" in shown.output, shown.output
    # the state column survives a CSV round trip
    out = write_test_file(rec, tmp_path / "out.csv")
    back = read_test_file(out)
    assert list(back.states["STATE"]) == ["PREP", "PREP", "FIRING"]
    assert np.array_equal(back.data, rec.data.astype(np.float32).astype(np.float64))


@pytest.mark.parametrize(
    ("header", "cells", "expected"),
    [
        ("Time [s]", ["0", "0.5"], [0.0, 0.5]),
        ("time", ["0", "0.5"], [0.0, 0.5]),
        ("t [µs]", ["0", "500000"], [0.0, 0.5]),
        ("Timestamp", ["2014-03-12T13:02:11.250", "2014-03-12T13:02:11.750"], [0.0, 0.5]),
        ("Date/Time", ["2014-03-12 23:59:59.900", "2014-03-13 00:00:00.400"], [0.0, 0.5]),
        ("Zeit", ["13:02:11,250", "13:02:11,750"], [0.0, 0.5]),  # time of day, decimal comma
        ("time", ["23:59:59.750", "00:00:00.250"], [0.0, 0.5]),  # past midnight
    ],
)
def test_time_columns(tmp_path: Path, header: str, cells: list[str], expected: list[float]) -> None:
    path = tmp_path / "T1.csv"
    delimiter = ";" if "," in cells[0] else ","
    rows = "".join(f"{c}{delimiter}{v}\n" for c, v in zip(cells, ("1", "2"), strict=True))
    path.write_text(f"{header}{delimiter}V2.P1\n{rows}", encoding="utf-8")
    rec = read_test_file(path)
    assert np.allclose(rec.t, expected, atol=1e-9)
    assert np.array_equal(rec["V2.P1"], [1.0, 2.0])


@pytest.mark.parametrize(("unit", "scale"), [("excel", 86400.0), ("labview", 1.0)])
def test_declared_serial_time(tmp_path: Path, unit: str, scale: float) -> None:
    (tmp_path / "T1.csv").write_text(
        f"Stamp,V2.P1\n41710.5,1\n{41710.5 + 0.25 / scale!r},2\n", encoding="utf-8"
    )
    campaign(tmp_path, "T1.csv", f'[csv]\ntime_column = "Stamp"\ntime_unit = "{unit}"\n')
    rec = open_campaign(tmp_path).load("T1")
    assert np.allclose(rec.t, [0.0, 0.25], atol=1e-6)


def test_declared_delimiter_that_is_wrong_is_named(tmp_path: Path) -> None:
    (tmp_path / "T1.csv").write_text("t;V2.P1\n0;1\n1;2\n", encoding="utf-8")
    campaign(tmp_path, "T1.csv", '[csv]\ndelimiter = ","\n')
    with pytest.raises(WorkbenchError) as e:
        open_campaign(tmp_path).load("T1")
    assert "delimiter ','" in e.value.problem and "splits on ';'" in e.value.problem


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty CSV file"),
        ("t,V2.P1,V2.P2\n0,1,2\n0.1,2", "truncated or corrupt CSV file"),
        ("t,V2.P1\n0,1\n0.1,2\n0.2,#!\n0.3,4\n", "invalid value '#!' in column 'V2.P1' at line 4"),
        ("t,V2.P1\n", "no data rows"),
    ],
)
def test_damaged_csv_is_one_line(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "T1.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(WorkbenchError) as e:
        read_test_file(path)
    assert e.value.path == path and fragment in e.value.problem, e.value.problem


def write_two_rate_mf4(path: Path) -> None:
    from asammdf import MDF, Signal

    fast = np.arange(200) * 0.001  # 1 kHz
    slow = np.arange(20) * 0.01  # 100 Hz
    mdf = MDF(version="4.10")
    mdf.append(
        [
            Signal(np.linspace(40, 41, 200), fast, name="PT_V2_1", unit="bar", comment="inlet"),
            Signal(
                np.array([b"PREP"] * 100 + [b"FIRING"] * 100),
                fast,
                name="STATE",
                encoding="utf-8",
            ),
        ],
        acq_name="fast",
    )
    mdf.append(
        [Signal(np.linspace(15, 16, 20), slow, name="TT_V2_IN", unit="degC", comment="water in")],
        acq_name="slow",
    )
    mdf.save(path, overwrite=True)
    mdf.close()


def test_mdf4_two_rates_units_comments_tags(tmp_path: Path) -> None:
    write_two_rate_mf4(tmp_path / "T1.mf4")
    campaign(tmp_path, "T1.mf4", '[tags]\nPT_V2_1 = "V2.P1"\nTT_V2_IN = "V2.T_in"\n')
    rec = open_campaign(tmp_path).load("T1")
    assert rec.channels == ("V2.P1", "V2.T_in") and rec.n_samples == 200  # fastest group
    assert np.allclose(rec["V2.P1"], np.linspace(40, 41, 200) * 1e5)
    # the 100 Hz channel is held (zero-order hold) onto the 1 kHz base
    assert np.allclose(rec["V2.T_in"][:10], 288.15) and np.isclose(
        rec["V2.T_in"][10], 288.15 + 1 / 19
    )
    assert rec.meta.extra["comments"] == {"V2.P1": "inlet", "V2.T_in": "water in"}
    assert list(rec.states["STATE"][[0, 99, 100]]) == ["PREP", "PREP", "FIRING"]
    # convert to CSV and MDF4 and back: values, states, comments kept
    for ext in ("mf4", "csv", "mcap"):
        out = write_test_file(rec, tmp_path / f"out.{ext}")
        back = read_test_file(out)
        assert np.array_equal(back.data, rec.data.astype(np.float32).astype(np.float64)), ext
        if ext == "mf4":
            assert back.meta.extra["comments"] == rec.meta.extra["comments"]
            assert list(back.states["STATE"]) == list(rec.states["STATE"])


def test_damaged_mf4_is_one_line(tmp_path: Path) -> None:
    write_two_rate_mf4(tmp_path / "good.mf4")
    data = (tmp_path / "good.mf4").read_bytes()
    for name, content in (("empty", b""), ("cut", data[:300]), ("junk", b"MDF     " + b"\0" * 64)):
        path = tmp_path / f"{name}.mf4"
        path.write_bytes(content)
        with pytest.raises(WorkbenchError) as e:
            read_test_file(path)
        assert e.value.path == path and "MDF file" in e.value.problem, e.value.problem


@pytest.mark.parametrize(
    ("unit", "si", "value", "expected"),
    [
        ("barg", "Pa", 1.0, 2.01325e5),
        ("psig", "Pa", 0.0, 101325.0),
        ("kPa gauge", "Pa", 10.0, 111325.0),
        ("bar(g)", "Pa", 1.0, 2.01325e5),
        ("degF", "K", 32.0, 273.15),
        ("°F", "K", 212.0, 373.15),
        ("m³/h", "kg/s", 3.6, 0.9991),
        ("L/min", "kg/s", 60.0, 0.9991),
        ("µs", "s", 5.0, 5e-6),
        ("mbar", "Pa", 3.0, 300.0),
    ],
)
def test_pint_units(unit: str, si: str, value: float, expected: float) -> None:
    out = to_si(np.array([value]), unit, si, channel="x", path=None)
    assert np.isclose(out[0], expected, rtol=1e-12), out


def test_gauge_uses_the_declared_ambient_and_display_units() -> None:
    conv = Conversion(ambient_pressure_pa=95000.0)
    assert to_si(np.array([2.0]), "barg", "Pa", channel="x", path=None, conversion=conv)[0] == (
        295000.0
    )
    assert to_display("Pa", np.array([45e5]))[0][0] == pytest.approx(45.0)
    values, label = to_display("K", np.array([288.15]))
    assert label == "°C" and values[0] == pytest.approx(15.0)
    assert to_display("kg/s", np.array([1.2]))[1] == "g/s"


@pytest.mark.parametrize(
    ("unit", "fragment"),
    [("barz", "unknown unit 'barz'"), ("L/min", "expected dimension: pressure")],
)
def test_bad_units_in_campaign(tmp_path: Path, unit: str, fragment: str) -> None:
    (tmp_path / "T1.csv").write_text("t,V2.P1\n0,1\n", encoding="utf-8")
    campaign(tmp_path, "T1.csv", f'[units]\n"V2.P1" = "{unit}"\n')
    with pytest.raises(WorkbenchError) as e:
        open_campaign(tmp_path)
    assert e.value.path == tmp_path / "campaign.toml" and fragment in e.value.problem


def test_every_option_key_and_variant_is_documented() -> None:
    from workbench.io import options

    text = (Path(__file__).parents[2] / "docs" / "formats.md").read_text(encoding="utf-8")
    for key in (*options._CSV_KEYS, *options._CONVERSION_KEYS, *options.OPTION_TABLES):
        assert f"`{key}`" in text or f"[{key}]" in text, key
    for word in ("barg", "psig", "kPa gauge", "L/min", "m³/h", "degF", "excel", "labview"):
        assert word in text, word
    assert "--layout samples" in text and ".mf4" in text and ".rrd" in text
