"""campaign.toml: round trip, strictness, and campaign mapping applied to a test file."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest

from workbench.campaign import (
    CampaignInfo,
    TestEntry,
    load_test,
    open_campaign,
    read_campaign_toml,
    write_campaign_toml,
)
from workbench.errors import WorkbenchError
from workbench.record import Fault, OperatingPoint

FULL = CampaignInfo(
    name="campaign_2014",
    bench="MASCOTTE",
    date=dt.date(2014, 6, 12),
    description="ATAC-HRM high mixture ratio tests",
    generator="workbench.sim 0.1",
    tags={"PT-V2-01": "V2.P1", "TT-V2-02": "V2.T_out"},
    units={"V2.P1": "bar", "V2.T_out": "degC"},
    reference={"V2": {"volume2_m3": 3.0e-4, "c0": 9.6e-4}, "M": {"q_nom_kg_s": 1.5}},
    tests=(
        TestEntry(
            "T01",
            "T01.mcap",
            ignition_s=2.0,
            nominal=True,
            operating_point=OperatingPoint(30.0, 4.5),
            description="nominal",
            seed=1,
        ),
        TestEntry(
            "T02",
            "T02.csv",
            ignition_s=2.0,
            nominal=False,
            seed=2,
            faults=(
                Fault("L3", "V2", 18.0, 0.01, 0.5),
                Fault("drift", "V1", 30.0, 0.0, 100.0, channel="V1.P2"),
            ),
        ),
        TestEntry("T03", "T03.parquet"),
    ),
)


def test_round_trip(tmp_path: Path) -> None:
    path = write_campaign_toml(FULL, tmp_path / "campaign.toml")
    assert read_campaign_toml(path) == FULL


def test_spec_example_parses(tmp_path: Path) -> None:
    path = tmp_path / "campaign.toml"
    path.write_text(
        '[campaign]\nname = "campaign_2014"\nbench = "MASCOTTE"\ndate = 2014-06-12\n'
        'description = "ATAC-HRM high mixture ratio tests"\n\n'
        '[tags]\n"PT-V2-01" = "V2.P1"\n\n[units]\n"V2.P1" = "bar"\n\n'
        "[reference.V2]\nvolume2_m3 = 3.0e-4\nc0 = 9.6e-4\n\n"
        '[[test]]\nid = "T01"\nfile = "T01.mcap"\nignition_s = 2.0\nnominal = true\n'
        "operating_point = { pc_bar = 30.0, mr = 4.5 }\n\n"
        '[[test.fault]]\nkind = "L3"\nsection = "V2"\nonset_s = 18.0\ntransient_s = 0.01\n'
        "intensity = 0.5\n"
    )
    info = read_campaign_toml(path)
    assert info.tags == {"PT-V2-01": "V2.P1"} and info.units == {"V2.P1": "bar"}
    assert info.reference == {"V2": {"volume2_m3": 3.0e-4, "c0": 9.6e-4}}
    (e,) = info.tests
    assert e.faults == (Fault("L3", "V2", 18.0, 0.01, 0.5),)
    assert e.meta(info.name).faults[0].onset_s == 16.0  # test time = file time - ignition


@pytest.mark.parametrize(
    ("edit", "fragments"),
    [
        (("[campaign]", "[campaing]"), ("top level", "unknown key 'campaing'", "'campaign'")),
        (
            ('bench = "MASCOTTE"', 'bench = "MASCOTTE"\nsite = "Palaiseau"'),
            ("campaign: unknown key 'site'",),
        ),
        (("kind = ", "knd = "), ("test[1].fault[0]", "unknown key 'knd'", "'kind'")),
        (("volume2_m3", "volume_2_m3"), ("reference.V2", "unknown key 'volume_2_m3'")),
        (("[reference.V2]", "[reference.V9]"), ("reference.V9", "unknown section 'V9'")),
        (('kind = "L3"', 'kind = "L4"'), ("unknown fault kind 'L4'",)),
        (("nominal = true", 'nominal = "yes"'), ("test[0].nominal", "expected true or false")),
        (("seed = 1", "seed = 1.5"), ("test[0].seed", "expected an integer")),
        (('"V2.P1" = "bar"', '"V2.P1" = "K"'), ("'K' is not a unit of 'Pa'",)),
        (('id = "T02"', 'id = "T01"'), ("duplicate test id 'T01'",)),
        (('channel = "V1.P2"', ""), ("a drift sensor fault needs the key 'channel'",)),
        (("[[test]]", "[[test]"), ("not valid TOML",)),
    ],
)
def test_strictness(edit: tuple[str, str], fragments: tuple[str, ...], tmp_path: Path) -> None:
    path = write_campaign_toml(FULL, tmp_path / "campaign.toml")
    text = path.read_text()
    assert edit[0] in text, edit
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(WorkbenchError) as info:
        read_campaign_toml(path)
    assert info.value.path == path
    for fragment in fragments:
        assert fragment in info.value.problem, info.value.problem


def _bench_csv(path: Path) -> None:
    """A bench export in its own tags and units: bar and degC, 100 samples at 1 kHz."""
    lines = ["t,PT-V2-01,TT-V2-02"]
    lines += [f"{i / 1000},{45 + 0.01 * i:.2f},{20 + 0.1 * i:.1f}" for i in range(100)]
    path.write_text("\n".join(lines) + "\n")


def test_file_in_a_campaign_gets_its_mapping_units_and_metadata(tmp_path: Path) -> None:
    info = CampaignInfo(
        name="bench",
        tags=FULL.tags,
        units=FULL.units,
        tests=(
            TestEntry(
                "R1", "R1.csv", ignition_s=0.05, nominal=False, faults=(Fault("L2", "V2", 0.08),)
            ),
        ),
    )
    write_campaign_toml(info, tmp_path / "campaign.toml")
    _bench_csv(tmp_path / "R1.csv")
    for rec in (load_test(tmp_path / "R1.csv"), open_campaign(tmp_path).load("R1")):
        assert rec.channels == ("V2.P1", "V2.T_out")
        assert np.allclose(rec["V2.P1"][:2], [45.0e5, 45.01e5])  # bar -> Pa
        assert np.allclose(rec["V2.T_out"][:2], [293.15, 293.25])  # degC -> K
        assert rec.meta.campaign == "bench" and rec.meta.test_id == "R1"
        assert np.isclose(rec.t[0], -0.05)
        assert np.isclose(rec.meta.faults[0].onset_s, 0.03)


def test_file_not_listed_by_the_campaign_opens_alone(tmp_path: Path) -> None:
    write_campaign_toml(CampaignInfo(name="bench", tags=FULL.tags), tmp_path / "campaign.toml")
    _bench_csv(tmp_path / "other.csv")
    rec = load_test(tmp_path / "other.csv")
    assert rec.channels == ("PT-V2-01", "TT-V2-02") and rec.meta.test_id == "other"


def test_unit_declared_twice_differently_is_an_error(tmp_path: Path) -> None:
    write_campaign_toml(
        CampaignInfo(name="c", units={"V2.P1": "bar"}, tests=(TestEntry("R1", "R1.csv"),)),
        tmp_path / "campaign.toml",
    )
    (tmp_path / "R1.csv").write_text("t,V2.P1 [kPa]\n0,1\n0.001,2\n")
    with pytest.raises(WorkbenchError, match="declared in 'kPa' by the file and in 'bar'"):
        load_test(tmp_path / "R1.csv")


def test_campaign_loads_lazily_and_iterates(tmp_path: Path) -> None:
    info = CampaignInfo(name="c", tests=(TestEntry("A", "A.csv"), TestEntry("B", "B.csv")))
    write_campaign_toml(info, tmp_path / "campaign.toml")
    (tmp_path / "A.csv").write_text("t,V2.P1\n0,1\n1,2\n")
    campaign = open_campaign(tmp_path)  # B.csv does not exist: nothing is read yet
    assert campaign.test_ids == ("A", "B") and len(campaign) == 2
    assert campaign.load("A")["V2.P1"].tolist() == [1.0, 2.0]
    with pytest.raises(WorkbenchError, match="no such file"):
        campaign.load("B")
    with pytest.raises(WorkbenchError, match="no test 'C'"):
        campaign.load("C")
