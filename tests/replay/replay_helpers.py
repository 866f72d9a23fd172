"""Records, traces and campaigns built in code for the replay tests."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workbench.campaign import CampaignInfo, TestEntry, write_campaign_toml
from workbench.diag.base import Status, Trace
from workbench.diag.pipeline import Analysis
from workbench.io import write_test_file
from workbench.record import Fault, OperatingPoint, TestMeta, TestRecord

SECTIONS = ("V1", "V2")


def make_record(
    test_id: str = "T01",
    *,
    n: int = 4000,
    rate_hz: float = 1000.0,
    faults: tuple[Fault, ...] = (),
    seed: int = 0,
    nominal: bool | None = None,
) -> TestRecord:
    """Random pressures/flows for two branches and a chamber pressure; -1 s .. n/rate - 1 s."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz - 1.0
    channels, rows = [], []
    for s in SECTIONS:
        for sig, mean, sd in (("P1", 45e5, 5e3), ("P2", 30e5, 5e3), ("Q", 1.2, 0.006)):
            channels.append(f"{s}.{sig}")
            rows.append(mean + sd * rng.standard_normal(n))
    for f in faults:  # the faulted branch's P2 rises by 20 kPa from the onset on
        rows[channels.index(f"{f.section}.P2")] += np.where(t >= f.onset_s, 2e4, 0.0)
    channels.append("chamber.Pc")
    rows.append(np.where(t < 0, 1e5, 30e5) + 1e3 * rng.standard_normal(n))
    data = np.asarray(rows).astype(np.float32).astype(np.float64)  # as if read from MCAP
    meta = TestMeta(
        campaign="camp",
        test_id=test_id,
        ignition_s=1.0,
        nominal=nominal if nominal is not None else (not faults),
        operating_point=OperatingPoint(30.0, 4.5),
        faults=faults,
    )
    return TestRecord(t, data, channels, meta)


def fake_diagnose(
    record: TestRecord, settings: float, sections: Sequence[str] = SECTIONS
) -> list[Trace]:
    """Two 'diagnosers' per branch with the Trace contract; ``settings`` scales the threshold.

    ``KF-P``: estimate 30 bar with a small wave and a variance; residual; two one-sided CUSUMs
    (paper Eq. 12 with delta = 1 sigma); ``redlines``: a flag only (every other series NaN),
    raised when P2 exceeds 30 bar + 4 sigma.
    """
    traces = []
    n = record.n_samples
    for s in (s for s in SECTIONS if s in sections):
        p2 = np.asarray(record[f"{s}.P2"])
        est = 30e5 + 1e3 * np.sin(record.t)
        var = np.full(n, 25e6) / np.arange(1, n + 1)
        res = p2 - est
        z = res / 5e3
        s1, s2 = np.zeros(n), np.zeros(n)
        for k in range(1, n):
            s1[k] = max(0.0, s1[k - 1] + z[k] - 0.5)
            s2[k] = max(0.0, s2[k - 1] - z[k] - 0.5)
        thr = 10.0 * settings
        status = np.full(n, int(Status.OK), dtype=np.int8)
        status[:200] = int(Status.WARMUP)
        flag = ((s1 > thr) | (s2 > thr)) & (status == int(Status.OK))
        traces.append(
            Trace(
                "KF-P",
                s,
                record.t,
                est,
                var,
                res,
                z,
                s1,
                s2,
                thr,
                flag,
                status,
                "P2",
                "Pa",
                f"{s}.P2",
            )
        )
        nan = np.full(n, np.nan)
        red = p2 > 30e5 + 4 * 5e3
        traces.append(
            Trace(
                "redlines",
                s,
                record.t,
                nan,
                nan,
                nan,
                nan,
                nan,
                nan,
                np.nan,
                red,
                np.zeros(n, np.int8),
            )
        )
    return traces


def write_campaign(folder: Path, n_tests: int = 2, *, n: int = 4000, ext: str = "csv") -> Path:
    """A campaign folder: T01 nominal, T02.. with an L3 fault on V2 at +1.5 s (test time)."""
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for k in range(n_tests):
        tid = f"T{k + 1:02d}"
        faults = () if k == 0 else (Fault("L3", "V2", 1.5, 0.01, 0.5),)
        rec = make_record(tid, n=n, faults=faults, seed=k)
        write_test_file(rec, folder / f"{tid}.{ext}")
        entries.append(TestEntry.from_meta(rec.meta, f"{tid}.{ext}"))
    write_campaign_toml(
        CampaignInfo(name="camp", description="replay tests", tests=tuple(entries)),
        folder / "campaign.toml",
    )
    return folder


def fake_analyse(record: TestRecord, run: Any) -> Analysis:
    """The analysis a replay writes: :func:`fake_diagnose` under the run's settings (a
    threshold scale), no sensor checks."""
    return Analysis(record.meta.test_id, record, fake_diagnose(record, run.settings))
