"""Numbers from campaign.toml, embedded metadata and options: finite and in range when read."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from inputs_helpers import assert_refused, edit_toml, make_campaign  # noqa: E402

from workbench.io import write_test_file  # noqa: E402


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("ignition_s = 0.1", "ignition_s = nan", "test[0].ignition_s"),
        ("ignition_s = 0.1", "ignition_s = inf", "test[0].ignition_s"),
        ("ignition_s = 0.1", "ignition_s = 1e300", "test[0].ignition_s"),
        ("onset_s = 0.3", "onset_s = nan", "test[0].fault[0].onset_s"),
        ("intensity = 0.5", "intensity = 5.0", "test[0].fault[0].intensity"),
        ("transient_s = 0.01", "transient_s = -1.0", "test[0].fault[0].transient_s"),
        ("pc_bar = 30.0", "pc_bar = -3.0", "test[0].operating_point.pc_bar"),
        ("mr = 4.5", "mr = 4.5\n[reference.V2]\nvolume2_m3 = 0", "volume2_m3"),
        ("mr = 4.5", "mr = 4.5\n[reference.V2]\ndensity_kg_m3 = -1", "density_kg_m3"),
        ("mr = 4.5", "mr = 4.5\n[reference.V2]\nc0 = nan", "reference.V2.c0"),
        ("nominal = false", 'nominal = "no"', "test[0].nominal"),
    ],
)
def test_a_bad_number_in_campaign_toml_names_the_key(
    tmp_path: Path, old: str, new: str, key: str
) -> None:
    camp = make_campaign(tmp_path / "camp", n_tests=1)
    edit_toml(camp / "campaign.toml", old, new)
    for command in (["info", camp], ["convert", camp, tmp_path / "out"]):
        assert_refused(tmp_path, command, "campaign.toml", key)


def _parquet_with(path: Path, **fields: str) -> None:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = dict(table.schema.metadata)
    for k, v in fields.items():
        meta[f"workbench.{k}".encode()] = v.encode()
    pq.write_table(table.replace_schema_metadata(meta), path)


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("nominal", '"no"', "nominal"),
        ("nominal", "1", "nominal"),
        ("ignition_s", "NaN", "ignition_s"),
        ("ignition_s", "1e400", "ignition_s"),
        (
            "faults",
            '[{"kind": "L3", "section": "V2", "onset_s": NaN, "transient_s": 0.01, '
            '"intensity": 0.5}]',
            "faults",
        ),  # fmt: skip
        ("operating_point", '{"pc_bar": "30", "mr": 4.5}', "pc_bar"),
        ("units", '{"V2.P1": 3}', "units"),
    ],
)
def test_bad_embedded_metadata_is_one_line(
    tmp_path: Path, key: str, value: str, fragment: str
) -> None:
    from inputs_helpers import small_record

    path = write_test_file(small_record(), tmp_path / "T01.parquet")
    _parquet_with(path, **{key: value})
    assert_refused(tmp_path, ["info", path], "T01.parquet", "embedded test metadata", fragment)


def test_nominal_no_embedded_is_not_read_as_yes(tmp_path: Path) -> None:
    from workbench.errors import WorkbenchError
    from workbench.io.metadata import meta_from_fields

    with pytest.raises(WorkbenchError, match="nominal"):
        meta_from_fields({"nominal": json.dumps("no")}, tmp_path / "x.mcap")


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["simulate", "out", "--duration", "inf"], "--duration"),
        (["simulate", "out", "--duration", "nan"], "--duration"),
        (["simulate", "out", "--seed", "-1"], "--seed"),
        (["simulate", "out", "--rate", "0"], "--rate"),
        (["simulate", "out", "--rate", "1e9", "--duration", "100"], "--rate"),
        (["simulate", "out", "--fault", "L3:V2:max:quick@nan"], "onset"),
        (["sweep", "camp", "--lambda", "2,nan"], "--lambda"),
        (["sweep", "camp", "--delta", "1e300"], "--delta"),
        (["sweep", "camp", "--workers", "-1"], "--workers"),
        (["check", "camp", "--settings", "s.toml", "--workers", "100000"], "--workers"),
        (["calibrate", "camp", "-o", "s.toml", "--target", "nan"], "--target"),
        (["benchmark", "--window", "0"], "--window"),
        (["benchmark", "--duration", "-5"], "--duration"),
        (["benchmark", "--seeds", "0"], "--seeds"),
        (["replay", "camp", "--web-port", "70000"], "--web-port"),
    ],
)
def test_bad_option_values_are_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], fragment: str
) -> None:
    make_campaign(tmp_path / "camp", n_tests=1)
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, args, fragment)
