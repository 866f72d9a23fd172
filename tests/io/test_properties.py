"""Property-based round trips (hypothesis): random channel sets, rates, lengths and values."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from workbench.channels import ALL_CHANNELS
from workbench.io import FORMATS, read_test_file, write_test_file
from workbench.record import Fault, OperatingPoint, TestMeta, TestRecord

_names = st.one_of(
    st.sampled_from(ALL_CHANNELS),
    st.from_regex(r"X\.[A-Za-z0-9_\-]{1,12}", fullmatch=True),  # a bench's own tags
)


@st.composite
def records(draw: st.DrawFn) -> TestRecord:
    channels = tuple(draw(st.lists(_names, min_size=1, max_size=8, unique=True)))
    n = draw(st.integers(min_value=1, max_value=2500))
    rate_hz = draw(st.sampled_from([1.0, 50.0, 100.0, 1000.0, 1024.0, 5000.0, 333.3]))
    start_s = draw(st.floats(min_value=-10.0, max_value=100.0, allow_nan=False))
    if draw(st.booleans()):
        t_file = start_s + np.arange(n) / rate_hz
    else:  # irregular, strictly increasing time stamps
        steps = draw(arrays(np.float64, n, elements=st.floats(1e-4, 1.0)))
        t_file = start_s + np.cumsum(steps)
    values = draw(
        arrays(
            np.float32,
            (len(channels), n),
            elements=st.floats(width=32, allow_nan=True, allow_infinity=True),
        )
    )
    ignition_s = draw(st.sampled_from([0.0, 2.0, 0.5, -1.25]))
    faults = tuple(
        Fault(kind, "V2", onset_s=draw(st.floats(-5.0, 150.0)), transient_s=tr, intensity=x)
        for kind, tr, x in draw(
            st.lists(
                st.tuples(
                    st.sampled_from(["L1", "L2", "L3"]),
                    st.sampled_from([0.01, 2.0]),
                    st.sampled_from([0.1, 0.3, 0.5]),
                ),
                max_size=2,
            )
        )
    )
    meta = TestMeta(
        campaign=draw(st.text(max_size=10)),
        test_id=draw(st.from_regex(r"T[0-9]{1,3}", fullmatch=True)),
        ignition_s=ignition_s,
        nominal=draw(st.sampled_from([True, False, None])),
        operating_point=draw(
            st.none() | st.builds(OperatingPoint, st.floats(1.0, 100.0), st.floats(1.0, 8.0))
        ),
        faults=faults,
        extra={"seed": draw(st.integers(0, 2**31))},
    )
    return TestRecord(t_file - ignition_s, values.astype(np.float64), channels, meta)


@pytest.mark.parametrize("fmt", tuple(FORMATS))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rec=records())
def test_round_trip(fmt: str, rec: TestRecord) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = write_test_file(rec, Path(folder) / f"{rec.meta.test_id}.{fmt}")
        back = read_test_file(path, meta=rec.meta if fmt == "csv" else None)
        twice = read_test_file(
            write_test_file(back, Path(folder) / f"again.{fmt}"),
            meta=rec.meta if fmt == "csv" else None,
        )
    assert back.channels == rec.channels
    assert np.array_equal(back.data, rec.data, equal_nan=True)  # float32 values: bit-exact
    assert np.array_equal(back.file_time, rec.file_time)  # the file's time base: bit-exact
    assert np.allclose(back.t, rec.t, rtol=0, atol=4 * np.finfo(float).eps * 200)
    assert back.meta == rec.meta
    assert twice.equals(back)  # a second round trip changes nothing
