"""I/O benchmark: load time, write time and file size per format for one long test.

A 150 s x 1 kHz x 35-channel test (the bench's sensor-noise levels on plausible nominal
values) is written and loaded through every adapter, against two baselines measured in the same
run: ``pandas.read_csv`` on the same CSV file, and an MCAP file holding one JSON message per
sample. The MCAP adapter is measured in both layouts: ``mcap`` (compact sample blocks, the
default) and ``mcap (per-sample)`` (one protobuf message per sample and section, the layout
plotting tools read); MDF4 (``mf4``, asammdf) too. Times are the best of ``--repeat`` runs.

    python benchmarks/io.py            # full size
    python benchmarks/io.py --seconds 20 --repeat 1   # quick look
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from workbench.channels import ALL_CHANNELS, si_unit
from workbench.io import read_test_file, write_test_file
from workbench.record import TestMeta, TestRecord

N_CHANNELS = 35


def bench_record(seconds: float, rate_hz: float, seed: int = 0) -> TestRecord:
    """Nominal levels plus sensor noise (0.05 bar, 0.5 % flow, 0.3 K) and a slow drift."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds * rate_hz))
    t_file = np.arange(n) / rate_hz
    channels = ALL_CHANNELS[:N_CHANNELS]
    data = np.empty((len(channels), n))
    drift = np.minimum(t_file / 5.0, 1.0)
    for k, name in enumerate(channels):
        unit = si_unit(name)
        if unit == "Pa":
            level, noise = 40.0e5, 0.05e5
        elif unit == "kg/s":
            level, noise = 1.2, 0.006
        elif unit == "K":
            level, noise = 300.0, 0.3
        else:
            level, noise = 4.5, 0.01
        data[k] = level * (0.9 + 0.1 * drift) + noise * rng.standard_normal(n)
    return TestRecord(t_file - 2.0, data, channels, TestMeta("bench", "B01", ignition_s=2.0))


def best_of(repeat: int, fn: Callable[[], object]) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def write_json_mcap(record: TestRecord, path: Path) -> None:
    """Baseline: one JSON message per sample (jsonschema-encoded MCAP)."""
    from mcap.writer import Writer

    schema = {"type": "object", "properties": {c: {"type": "number"} for c in record.channels}}
    t_file = record.file_time
    rows = record.data.astype(np.float32).T.tolist()
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Sample", "jsonschema", json.dumps(schema).encode())
        cid = w.register_channel("/samples", "json", sid)
        for i, row in enumerate(rows):
            msg = {"t": float(t_file[i]), **dict(zip(record.channels, row, strict=True))}
            ns = int(round(t_file[i] * 1e9))
            w.add_message(cid, log_time=ns, data=json.dumps(msg).encode(), publish_time=ns)
        w.finish()


def read_json_mcap(path: Path) -> np.ndarray:
    from mcap.reader import make_reader

    with path.open("rb") as f:
        rows = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages()]
    names = [k for k in rows[0] if k != "t"]
    return np.array([[r[k] for k in names] for r in rows]).T


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=150.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    import pandas as pd

    record = bench_record(args.seconds, args.rate)
    raw_f32 = record.data.size * 4
    print(
        f"test: {args.seconds:g} s x {args.rate:g} Hz x {len(record.channels)} channels "
        f"= {record.n_samples} samples; raw float32 size {raw_f32 / 1e6:.1f} MB"
    )
    results: dict[str, tuple[float, float, int]] = {}
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder)
        for fmt in ("mcap", "parquet", "csv", "tdms", "mf4"):
            path = base / f"B01.{fmt}"
            w = best_of(args.repeat, lambda p=path: write_test_file(record, p))
            r = best_of(args.repeat, lambda p=path: read_test_file(p))
            results[fmt] = (r, w, path.stat().st_size)
        path = base / "B01_samples.mcap"
        w = best_of(args.repeat, lambda p=path: write_test_file(record, p, layout="samples"))
        r = best_of(args.repeat, lambda p=path: read_test_file(p))
        results["mcap (per-sample)"] = (r, w, path.stat().st_size)
        csv_path = base / "B01.csv"
        r = best_of(args.repeat, lambda: pd.read_csv(csv_path))
        results["pandas.read_csv (same CSV)"] = (r, float("nan"), csv_path.stat().st_size)
        json_path = base / "B01_json.mcap"
        w = best_of(1, lambda: write_json_mcap(record, json_path))
        r = best_of(1, lambda: read_json_mcap(json_path))
        results["JSON-per-sample MCAP"] = (r, w, json_path.stat().st_size)

    print(f"{'format':28s} {'load s':>8s} {'write s':>8s} {'size MB':>8s} {'x raw f32':>9s}")
    for name, (r, w, size) in results.items():
        print(f"{name:28s} {r:8.3f} {w:8.3f} {size / 1e6:8.1f} {size / raw_f32:9.2f}")
    mcap_load, mcap_write, mcap_size = results["mcap"]
    per_load, per_write, per_size = results["mcap (per-sample)"]
    print(
        f"MCAP layouts: per-sample / blocks = {per_size / mcap_size:.1f} x size, "
        f"{per_write / mcap_write:.0f} x write time, {per_load / mcap_load:.0f} x load time"
    )
    json_load, _, json_size = results["JSON-per-sample MCAP"]
    pandas_load = results["pandas.read_csv (same CSV)"][0]
    print(
        f"ratios: JSON-per-sample MCAP load / MCAP load = {json_load / mcap_load:.0f}, "
        f"pandas.read_csv load / MCAP load = {pandas_load / mcap_load:.1f}, "
        f"JSON-per-sample size / MCAP size = {json_size / mcap_size:.1f}"
    )
    print(
        f"goals: MCAP load {mcap_load:.3f} s (<= 0.3 s: {'yes' if mcap_load <= 0.3 else 'NO'}), "
        f"size {mcap_size / raw_f32:.2f} x raw float32 "
        f"(<= 1.3: {'yes' if mcap_size <= 1.3 * raw_f32 else 'NO'})"
    )


if __name__ == "__main__":
    main()
