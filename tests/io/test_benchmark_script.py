"""benchmarks/io.py keeps running (small size; no wall time is asserted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "io.py"


def test_benchmark_prints_every_format_and_both_baselines() -> None:
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--seconds", "2", "--repeat", "1"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    rows = ("mcap", "parquet", "csv", "tdms", "mf4", "mcap (per-sample)", "pandas.read_csv")
    for row in (*rows, "JSON-per-sample MCAP", "MCAP layouts:"):
        assert row in out, out
    assert "2000 samples" in out and "ratios:" in out and "goals:" in out
