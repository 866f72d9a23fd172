"""One conformance suite over every adapter: the same test gives the same record from each.

Given the precision decision (samples stored as float32, time as float64), MCAP, Parquet, CSV
and TDMS give bit-identical records; against the float64 original, the samples are exactly the
float32-rounded values and the time base is within one float64 rounding of the file time.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from io_helpers import make_record, quantised

from workbench.campaign import (
    CampaignInfo,
    TestEntry,
    load_test,
    open_campaign,
    write_campaign_toml,
)
from workbench.io import FORMATS, adapter_for, read_test_file, write_test_file
from workbench.record import TestRecord

ADAPTERS = tuple(FORMATS)  # every registered format (all of them are written here)


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, TestRecord]:
    folder = tmp_path_factory.mktemp("conformance")
    record = make_record(n_samples=2345, seed=11)
    entries = []
    for fmt in ADAPTERS:
        file = f"{fmt.upper()}.{fmt}"
        write_test_file(record.with_meta(test_id=fmt.upper()), folder / file)
        entries.append(replace(TestEntry.from_meta(record.meta, file), id=fmt.upper()))
    write_campaign_toml(
        CampaignInfo(name=record.meta.campaign, tests=tuple(entries)), folder / "campaign.toml"
    )
    return folder, record


@pytest.mark.parametrize("fmt", ADAPTERS)
def test_adapter_declares_its_format(fmt: str) -> None:
    adapter = adapter_for(f"x.{fmt}")
    assert adapter.name == fmt and f".{fmt}" in adapter.extensions and adapter.writable


@pytest.mark.parametrize("fmt", ADAPTERS)
def test_same_record_from_every_adapter(fmt: str, campaign_dir: tuple[Path, TestRecord]) -> None:
    folder, original = campaign_dir
    campaign = open_campaign(folder)
    reference = campaign.load("MCAP")
    got = campaign.load(fmt.upper())
    assert got.channels == reference.channels == original.channels
    assert np.array_equal(got.t, reference.t)  # bit-exact between formats
    assert np.array_equal(got.data, reference.data, equal_nan=True)
    assert got.meta == replace(reference.meta, test_id=fmt.upper())
    # against the float64 original: float32-rounded samples, time within one rounding
    assert np.array_equal(got.data, quantised(original), equal_nan=True)
    assert np.max(np.abs(got.t - original.t)) <= 4 * np.finfo(float).eps * 150.0
    assert got.meta.faults == original.meta.faults


@pytest.mark.parametrize("fmt", ADAPTERS)
def test_lone_file_gives_the_same_samples(fmt: str, campaign_dir: tuple[Path, TestRecord]) -> None:
    folder, original = campaign_dir
    alone = read_test_file(folder / f"{fmt.upper()}.{fmt}")  # no campaign applied
    assert alone.channels == original.channels
    assert np.array_equal(alone.data, quantised(original), equal_nan=True)
    in_campaign = load_test(folder / f"{fmt.upper()}.{fmt}")
    assert in_campaign.meta.campaign == original.meta.campaign
    if fmt != "csv":  # CSV carries no metadata of its own
        assert alone.meta == replace(original.meta, test_id=fmt.upper())
        assert np.array_equal(alone.t, in_campaign.t)


@pytest.mark.parametrize("fmt", ADAPTERS)
def test_float64_values_are_quantised_to_float32(fmt: str, tmp_path: Path) -> None:
    """The documented tolerance: relative error at most 2**-24 (half a float32 ulp)."""
    rng = np.random.default_rng(5)
    t = np.arange(500) * 1e-3
    data = rng.uniform(-1e7, 1e7, size=(2, 500))
    rec = TestRecord(t, data, ("V2.P1", "V3.P2"))
    back = read_test_file(write_test_file(rec, tmp_path / f"q.{fmt}"))
    rel = np.abs(back.data - data) / np.abs(data)
    assert rel.max() <= 2.0**-24
    assert rel.max() > 0  # they really are quantised, not stored in float64
    assert np.array_equal(back.t, t)
