"""Speed and size of ``workbench replay`` on one 150 s x 1 kHz test.

    python benchmarks/replay.py [--repeat 3] [--keep DIR]

Simulates a two-test campaign once (a nominal test, and a test with an L3 fault on V2 at
+60 s; 2 s before ignition + 148 s after it = 150 s at 1 kHz), calibrates settings on the
nominal test and saves them, then, in this process:

- times ``replay(F01.mcap, --settings)`` (load + every diagnoser on every branch + write the
  .rrd) and, as baselines, loading alone and loading + diagnosing (no logging);
- times the ``workbench replay`` command in a fresh process (imports and numba cache loads
  included);
- prints the .rrd size against the test's MCAP size, for the chosen layout and for the
  alternatives measured on the same traces: float64 outputs, one entity per signal, and two
  settings (A/B) in one recording;
- times the replay of the shipped ``campaigns/campaign_2014`` (calibration included).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _make_campaign(root: Path) -> Path:
    from workbench.record import Fault
    from workbench.sim import SimSpec, simulate_campaign

    folder = root / "c150"
    if (folder / "campaign.toml").is_file():
        return folder
    specs = [
        SimSpec("N01", duration_s=148.0, seed=11),
        SimSpec("F01", duration_s=148.0, seed=12, faults=(Fault("L3", "V2", 60.0, 0.01, 0.3),)),
    ]
    simulate_campaign(folder, "c150", specs, force=True)
    return folder


def _per_signal_size(path: Path, record, traces) -> int:  # type: ignore[no-untyped-def]
    """The naive layout, for comparison: one entity per measured channel and per output."""
    import rerun as rr

    from workbench.replay.logger import logged_values, time_indexes

    rec = rr.RecordingStream("bench", recording_id="per_signal")
    rec.save(path)
    idx = time_indexes(record.t, np.arange(record.n_samples))
    for ch in record.channels:
        rec.send_columns(f"/m/{ch}", indexes=idx, columns=rr.Scalars.columns(scalars=record[ch]))
    for tr in traces:
        if np.isfinite(tr.estimate).any():
            rec.send_columns(
                f"/d/{tr.key}/estimate",
                indexes=idx,
                columns=rr.Measurements.columns(
                    values=logged_values(tr.estimate, "float32"),
                    variances=logged_values(tr.variance, "float32"),
                ),
            )
        if np.isfinite(tr.residual).any():
            for name in ("residual", "s1", "s2"):
                rec.send_columns(
                    f"/d/{tr.key}/{name}",
                    indexes=idx,
                    columns=rr.Scalars.columns(scalars=logged_values(getattr(tr, name), "float32")),
                )
    rec.flush()
    rec.disconnect()
    return path.stat().st_size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="folder for the data (kept)")
    args = ap.parse_args()

    from workbench import diag
    from workbench.campaign import open_campaign
    from workbench.diag.settings import save_settings
    from workbench.replay.run import replay

    root = args.keep or Path(tempfile.mkdtemp(prefix="replay_bench_"))
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    folder = _make_campaign(root)
    print(f"campaign: {folder} (prepared in {time.perf_counter() - t0:.1f} s)")
    camp = open_campaign(folder)
    settings = diag.calibrate([camp.load("N01")])
    settings_a = root / "A.toml"
    save_settings(settings, settings_a)
    settings_b = root / "B.toml"
    save_settings(settings.with_cusum(lambda_=4.0), settings_b)
    test_file = camp.path_of("F01")
    mcap_bytes = test_file.stat().st_size
    record = camp.load("F01")
    print(
        f"test: {test_file.name}, {record.n_samples} samples x {len(record.channels)} channels "
        f"({record.duration_s:.1f} s at {record.sample_rate_hz:.0f} Hz), "
        f"MCAP {mcap_bytes / 1e6:.1f} MB"
    )
    diag.run_diagnosers(record, settings)  # warm the compiled kernels

    def best(fn) -> float:  # type: ignore[no-untyped-def]
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        return min(times)

    out = root / "F01.rrd"
    t_load = best(lambda: camp.load("F01"))
    t_diag = best(lambda: diag.run_diagnosers(camp.load("F01"), settings))
    t_replay = best(lambda: replay(test_file, [settings_a], out, force=True))
    rrd_bytes = out.stat().st_size
    print(f"\nin this process (best of {args.repeat}):")
    print(f"  load                          {t_load:6.2f} s")
    print(f"  load + diagnose               {t_diag:6.2f} s")
    print(
        f"  replay (load, diagnose, write) {t_replay:5.2f} s   "
        f"= {t_replay / t_diag:.2f} x load + diagnose; writing costs {t_replay - t_diag:.2f} s"
    )

    cli = [sys.executable, "-m", "workbench.cli.main"]
    exe = Path(sys.executable).parent / "workbench"
    if exe.exists():
        cli = [str(exe)]
    cmd = cli + ["replay", str(test_file), "--settings", str(settings_a), "-o", str(out), "--force"]
    walls = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - t)
    print(
        f"  `workbench replay` in a fresh process: {min(walls):.2f} s best, "
        f"{statistics.median(walls):.2f} s median (goal <= 2 s)"
    )

    print("\nsize against the MCAP of the test (goal <= 3 x):")
    print(
        f"  chosen layout (float32 outputs)  {rrd_bytes / 1e6:6.1f} MB  "
        f"{rrd_bytes / mcap_bytes:5.2f} x"
    )
    traces = diag.run_diagnosers(record, settings)
    out64 = root / "F01_f64.rrd"
    replay(test_file, [settings_a], out64, force=True, precision="float64")
    b64 = out64.stat().st_size
    print(f"  same, float64 outputs            {b64 / 1e6:6.1f} MB  {b64 / mcap_bytes:5.2f} x")
    naive = _per_signal_size(root / "F01_per_signal.rrd", record, traces)
    print(f"  one entity per signal (float32)  {naive / 1e6:6.1f} MB  {naive / mcap_bytes:5.2f} x")
    out_ab = root / "F01_AB.rrd"
    replay(test_file, [settings_a, settings_b], out_ab, force=True)
    bab = out_ab.stat().st_size
    print(f"  two settings A/B in one file     {bab / 1e6:6.1f} MB  {bab / mcap_bytes:5.2f} x")
    meas_only = root / "F01_meas.rrd"
    _meas_only_size(meas_only, record)
    bm = meas_only.stat().st_size
    print(f"  of which measured channels only  {bm / 1e6:6.1f} MB  {bm / mcap_bytes:5.2f} x")
    shipped = Path(__file__).resolve().parents[1] / "campaigns" / "campaign_2014"
    if (shipped / "campaign.toml").is_file():
        t = time.perf_counter()
        res = replay(shipped, (), root / "campaign_2014.rrd", force=True)
        wall = time.perf_counter() - t
        mcaps = sum(p.stat().st_size for p in shipped.glob("*.mcap"))
        print(
            f"\nshipped campaign_2014 ({len(res.tests)} tests, calibration on its nominal tests "
            f"included): {wall:.2f} s, {res.size_bytes / 1e6:.1f} MB = "
            f"{res.size_bytes / mcaps:.2f} x its MCAPs"
        )
    if args.keep is None:
        for p in root.rglob("*.rrd"):
            os.unlink(p)


def _meas_only_size(path: Path, record) -> None:  # type: ignore[no-untyped-def]
    import rerun as rr

    from workbench.replay import logger

    rec = rr.RecordingStream("bench", recording_id="meas")
    rec.save(path)
    logger.log_record(rec, record)
    rec.flush()
    rec.disconnect()


if __name__ == "__main__":
    main()
