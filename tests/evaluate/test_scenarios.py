"""The scenario matrix, cell names, timing checks and seeds."""

from __future__ import annotations

import pytest

from workbench.errors import WorkbenchError
from workbench.evaluate.scenarios import (
    CALIBRATION_SEED0,
    BenchConfig,
    Cell,
    calibration_jobs,
    full_matrix,
    make_jobs,
    parse_cells,
)


def test_full_matrix_is_the_papers() -> None:
    cells = full_matrix()
    assert len(cells) == 3 * 2 * 3 + 1
    assert cells[-1] == Cell("nominal")
    assert {c.failure for c in cells} == {"L1", "L2", "L3", "nominal"}
    assert Cell("L3", "slow", "low") in cells


def test_cell_fault_truth() -> None:
    f = Cell("L3", "slow", "mid").fault(14.0)
    assert (f.kind, f.section, f.onset_s, f.transient_s, f.intensity) == ("L3", "V2", 14.0,
                                                                          2.0, 0.3)  # fmt: skip
    assert Cell("L1", "quick", "max").fault(1.0).section == "GH2"
    assert Cell("nominal").fault(14.0) is None


def test_parse_cells_wildcards_and_dedup() -> None:
    assert parse_cells(["L3/quick/max"]) == (Cell("L3", "quick", "max"),)
    cells = parse_cells(["L3/*/max", "L3/quick/max,nominal"])
    assert cells == (Cell("L3", "quick", "max"), Cell("L3", "slow", "max"), Cell("nominal"))
    assert len(parse_cells(["*/*/*"])) == 18


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("L4/quick/max", "unknown failure 'L4'"),
        ("L3/fast/max", "unknown transient 'fast'"),
        ("L3/quick", "not FAILURE/TRANSIENT/INTENSITY"),
        (",", "no cell selected"),
    ],
)
def test_parse_cells_errors(spec: str, message: str) -> None:
    with pytest.raises(WorkbenchError, match=message):
        parse_cells([spec])


def test_default_timing_fits_thirty_second_tests() -> None:
    c = BenchConfig().validate()
    assert c.onset == 14.0
    assert c.windows.nominal == (4.0, 14.0) and c.windows.failure == (14.0, 24.0)


def test_too_short_test_is_refused_with_the_length_needed() -> None:
    with pytest.raises(WorkbenchError, match="need at least 26 s"):
        BenchConfig(duration_s=20.0).validate()
    BenchConfig(duration_s=12.0, window_s=3.0).validate()  # short tests for the test suite


def test_seeds_and_calibration_seeds_are_disjoint() -> None:
    cfg = BenchConfig()
    jobs = make_jobs(full_matrix(), 10, cfg)
    assert len(jobs) == 190
    cal = calibration_jobs(3, cfg)
    assert {j.seed for j in jobs}.isdisjoint({j.seed for j in cal})
    assert min(j.seed for j in cal) == CALIBRATION_SEED0
    sim_seeds = {j.sim_seed for j in jobs} | {j.sim_seed for j in cal}
    assert len(sim_seeds) == len(jobs) + len(cal)  # every test its own noise realisation
    # stable across runs (not Python's salted hash)
    assert jobs[0].sim_seed == make_jobs(full_matrix(), 1, cfg)[0].sim_seed
    assert jobs[0].test_id == "L1_quick_max_s000"
    with pytest.raises(WorkbenchError, match="--seeds"):
        make_jobs(full_matrix(), 0, cfg)


def test_operating_points_fixed_or_spread() -> None:
    from workbench.evaluate.scenarios import MR_RANGE, NOMINAL_POINT, PC_RANGE_BAR

    fixed = make_jobs(full_matrix(), 3, BenchConfig())
    assert {j.operating_point for j in fixed} == {NOMINAL_POINT}
    spread = make_jobs(full_matrix(), 3, BenchConfig(spread_operating_point=True))
    points = [j.operating_point for j in spread]
    assert len(set(points)) == len(points)
    assert all(PC_RANGE_BAR[0] <= p.pc_bar <= PC_RANGE_BAR[1] for p in points)
    assert all(MR_RANGE[0] <= p.mr <= MR_RANGE[1] for p in points)
    again = make_jobs(full_matrix(), 3, BenchConfig(spread_operating_point=True))
    assert [j.operating_point for j in again] == points  # reproducible
