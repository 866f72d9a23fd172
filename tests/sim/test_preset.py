"""The shipped demo archive is what the preset builds, bit for bit, and stays small."""

from __future__ import annotations

from pathlib import Path

from workbench.campaign import open_campaign
from workbench.sim.campaign import simulate_campaign
from workbench.sim.presets import campaign_2014

SHIPPED = Path(__file__).resolve().parents[2] / "campaigns" / "campaign_2014"


def test_preset_covers_nominal_tests_and_every_fault_kind():
    specs = campaign_2014()
    kinds = {f.kind for s in specs for f in s.faults}
    assert {"L1", "L2", "L3"} <= kinds and kinds & {"bias", "drift", "stuck", "dropout"}
    nominal = [s for s in specs if not s.faults]
    assert len(nominal) >= 3
    assert len({s.operating_point for s in nominal}) == len(nominal)
    assert all(60.0 <= s.duration_s <= 150.0 for s in specs)


def test_shipped_archive_is_reproduced_by_the_preset(tmp_path):
    camp = open_campaign(SHIPPED)
    specs = campaign_2014()
    assert camp.test_ids == tuple(s.test_id for s in specs)
    shortest = min(specs, key=lambda s: s.duration_s)
    simulate_campaign(tmp_path, "campaign_2014", [shortest], "mcap")
    name = f"{shortest.test_id}.mcap"
    assert (tmp_path / name).read_bytes() == (SHIPPED / name).read_bytes()
    entry = camp.entry(shortest.test_id)
    assert entry.seed == shortest.seed and entry.operating_point == shortest.operating_point


def test_shipped_archive_stays_under_15_mb():
    total = sum(p.stat().st_size for p in SHIPPED.iterdir())
    assert total < 15e6


def test_shipped_test_loads_as_the_simulated_record():
    """T11 (stuck sensor + dropout): same channels, time base, NaNs and ground truth; values
    equal to the file's float32 precision."""
    import numpy as np

    from workbench.sim import simulate

    spec = next(s for s in campaign_2014() if s.test_id == "T11")
    want = simulate(spec).record
    got = open_campaign(SHIPPED).load("T11")
    assert got.channels == want.channels
    np.testing.assert_allclose(got.t, want.t, atol=1e-9)
    assert np.array_equal(np.isnan(got.data), np.isnan(want.data))
    assert np.isnan(got["M.Q"]).sum() > 0
    scale = np.nanmax(np.abs(want.data), axis=1, keepdims=True)
    assert np.nanmax(np.abs(got.data - want.data) / scale) < 1e-6
    assert got.meta.faults == want.meta.faults
    assert got.meta.operating_point == want.meta.operating_point
