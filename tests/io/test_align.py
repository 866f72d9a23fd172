"""Multi-rate alignment: zero-order hold onto the fastest channel's time stamps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.align import align_streams
from workbench.io import read_test_file


def test_slow_channel_is_held_onto_the_fast_base() -> None:
    t_fast = np.arange(10) * 0.001
    t_slow = np.array([0.0025, 0.0055])
    t, data, names = align_streams(
        {"fast": (t_fast, np.arange(10.0)), "slow": (t_slow, np.array([7.0, 8.0]))}
    )
    assert names == ("fast", "slow")
    assert np.array_equal(t, t_fast)
    assert np.array_equal(data[0], np.arange(10.0))
    # NaN before the first slow sample, then its latest value at or before each time
    expected = [np.nan, np.nan, np.nan, 7, 7, 7, 8, 8, 8, 8]
    assert np.array_equal(data[1], expected, equal_nan=True)


def test_gap_longer_than_two_periods_is_missing() -> None:
    t_fast = np.arange(100) * 0.01
    t_slow = np.array([0.0, 0.1, 0.2, 0.9])  # a 0.7 s gap in a 0.1 s channel
    _, data, _ = align_streams({"f": (t_fast, t_fast), "s": (t_slow, np.arange(4.0))})
    assert data[1, 20] == 2.0 and data[1, 40] == 2.0  # held within two periods (0.2 s)
    assert np.isnan(data[1, 41:90]).all()  # then missing until the next sample
    assert data[1, 90] == 3.0


def test_requested_rate_gives_a_uniform_grid() -> None:
    t, data, _ = align_streams(
        {"a": (np.array([0.0, 0.5, 1.0]), np.array([1.0, 2.0, 3.0]))}, rate_hz=4.0
    )
    assert np.allclose(t, [0, 0.25, 0.5, 0.75, 1.0])
    assert np.array_equal(data[0], [1, 1, 2, 2, 3])


@settings(max_examples=60, deadline=None)
@given(
    fast_n=st.integers(2, 400),
    slow_every=st.integers(1, 37),
    offset=st.floats(0.0, 0.05),
)
def test_never_uses_a_value_from_the_future(fast_n: int, slow_every: int, offset: float) -> None:
    t_fast = np.arange(fast_n) * 1e-3
    t_slow = offset + np.arange(0, fast_n, slow_every) * 1e-3
    v_slow = np.arange(t_slow.size, dtype=float)
    t, data, _ = align_streams({"f": (t_fast, t_fast), "s": (t_slow, v_slow)})
    for i, ti in enumerate(t):  # the base is the fastest channel's (either, at equal rates)
        before = np.flatnonzero(t_slow <= ti)
        if before.size == 0:
            assert np.isnan(data[1, i])
        elif not np.isnan(data[1, i]):
            assert data[1, i] == v_slow[before[-1]]  # the latest sample at or before t


def test_csv_with_gaps_per_column_loads(tmp_path: Path) -> None:
    """Empty cells are dropouts (NaN), not a different rate."""
    path = tmp_path / "T.csv"
    path.write_text("t,V2.P1,V2.Q\n0,1,\n0.001,,2\n0.002,3,nan\n")
    rec = read_test_file(path)
    assert np.array_equal(rec["V2.P1"], [1, np.nan, 3], equal_nan=True)
    assert np.array_equal(rec["V2.Q"], [np.nan, 2, np.nan], equal_nan=True)


def test_loader_aligns_onto_a_requested_rate(tmp_path: Path) -> None:
    path = tmp_path / "T.csv"
    path.write_text("t,V2.P1\n0,1\n0.004,2\n0.008,3\n")
    rec = read_test_file(path, rate_hz=500.0)
    assert np.allclose(rec.t, [0, 0.002, 0.004, 0.006, 0.008])
    assert np.array_equal(rec["V2.P1"], [1, 1, 2, 2, 3])
