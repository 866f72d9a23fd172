"""Round trips through every written format: the same record comes back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from io_helpers import WRITTEN_FORMATS, quantised

from workbench.io import read_test_file, write_test_file
from workbench.record import TestRecord


@pytest.mark.parametrize("fmt", WRITTEN_FORMATS)
def test_round_trip_values(fmt: str, record: TestRecord, tmp: Path) -> None:
    path = write_test_file(record, tmp / f"T07.{fmt}")
    back = read_test_file(path, meta=record.meta if fmt == "csv" else None)
    assert back.channels == record.channels
    assert np.array_equal(back.data, quantised(record), equal_nan=True)
    assert np.allclose(back.t, record.t, rtol=0, atol=1e-12)
    assert back.meta == record.meta
    assert np.isnan(back["M.P1"][3:6]).all()
