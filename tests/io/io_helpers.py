"""Helpers of the I/O tests (imported by name: conftest puts this folder on ``sys.path``)."""

from __future__ import annotations

import numpy as np

from workbench.channels import ALL_CHANNELS
from workbench.record import Fault, OperatingPoint, TestMeta, TestRecord

#: Formats the library writes (TDMS is written too, see test_tdms.py).
WRITTEN_FORMATS = ("mcap", "parquet", "csv", "mf4")


def make_record(
    n_samples: int = 1500,
    rate_hz: float = 1000.0,
    channels: tuple[str, ...] = ALL_CHANNELS,
    seed: int = 0,
    ignition_s: float = 2.0,
) -> TestRecord:
    """A record with plausible magnitudes per unit, a few dropouts and full metadata."""
    rng = np.random.default_rng(seed)
    t_file = np.arange(n_samples) / rate_hz
    scale = {"P": 3.0e6, "Q": 1.2, "T": 300.0}
    data = np.empty((len(channels), n_samples))
    for k, name in enumerate(channels):
        signal = name.split(".")[-1]
        base = scale.get(signal[0], 4.5)
        data[k] = base * (1.0 + 0.01 * rng.standard_normal(n_samples))
    if n_samples > 10:
        data[0, 3:6] = np.nan  # a dropout
    meta = TestMeta(
        campaign="unit_campaign",
        test_id="T07",
        ignition_s=ignition_s,
        nominal=False,
        operating_point=OperatingPoint(pc_bar=30.0, mr=4.5),
        faults=(
            Fault("L3", "V2", onset_s=0.5, transient_s=0.01, intensity=0.3),
            Fault("bias", "V1", onset_s=0.7, transient_s=0.0, intensity=1.0e4, channel="V1.P2"),
        ),
        extra={"seed": seed},
    )
    return TestRecord(t_file - ignition_s, data, channels, meta)


def quantised(record: TestRecord) -> np.ndarray:
    """What a written file gives back: samples rounded to float32 (the precision decision)."""
    return record.data.astype(np.float32).astype(np.float64)
