"""The whole benchmark: calibrate, fan the jobs out, collect and report (``workbench benchmark``).

1. Calibration: ``n_calibration`` nominal runs with seeds disjoint from the scored ones are
   simulated (on the cluster) and :func:`workbench.diag.calibrate` identifies the references,
   noise levels and thresholds: the **calibrated** setting. With ``settings_file``, that file
   replaces the calibration (the setting is then named ``custom``).
2. The **paper** setting is the same references with the paper's CUSUM: ``lambda = 2``,
   ``delta`` = each residual's nominal noise sigma, no persistence.
3. Every job (cell x seed) simulates its test and scores every diagnoser under both settings,
   and re-decides the calibrated setting's CUSUMs with every threshold scaled (the trade-off).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.bench.cluster import default_workers, job_runner
from workbench.bench.jobs import JobInput, run_job, simulate_nominal
from workbench.bench.report import RESULT_COLUMNS, TRADEOFF_COLUMNS, results_frame, write_report
from workbench.bench.scenarios import (
    MR_RANGE,
    NOMINAL_POINT,
    PC_RANGE_BAR,
    BenchConfig,
    Cell,
    calibration_jobs,
    full_matrix,
    make_jobs,
)

__all__ = ["DEFAULT_SCALES", "BenchmarkResult", "run_benchmark", "paper_setting"]

#: Factors on every calibrated CUSUM threshold for the gd-fd trade-off (1 = calibrated).
DEFAULT_SCALES: tuple[float, ...] = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0)


@dataclass
class BenchmarkResult:
    results: pd.DataFrame
    tradeoff: pd.DataFrame
    info: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    job_cpu_s: float = 0.0  # CPU time summed over the scored jobs [s]


def paper_setting(settings: Any) -> Any:
    """The paper's CUSUM on given references: lambda = 2, delta = noise sigma, no persistence."""
    return settings.with_cusum(lambda_=2.0, delta_sigma=1.0, persist_s=0.0)


def run_benchmark(
    *,
    cells: Sequence[Cell] | None = None,
    seeds: int = 10,
    config: BenchConfig | None = None,
    settings_file: str | Path | None = None,
    n_calibration: int = 3,
    threshold_scales: Sequence[float] = DEFAULT_SCALES,
    workers: int | None = None,
    scheduler: str | None = None,
) -> BenchmarkResult:
    """Run the matrix (default: every cell with the nominal one) and return the tables."""
    from workbench import diag

    start = time.perf_counter()
    config = (config or BenchConfig()).validate()
    cells = tuple(cells) if cells is not None else full_matrix()
    jobs = make_jobs(cells, seeds, config)
    with job_runner(workers=workers, scheduler=scheduler) as run:
        if settings_file is not None:
            base = diag.load_settings(Path(settings_file))
            base_name, base_source = "custom", str(settings_file)
        else:
            cal = calibration_jobs(n_calibration, config)
            base = diag.calibrate(run(simulate_nominal, cal))
            base_name = "calibrated"
            base_source = (f"calibrated on {len(cal)} nominal runs, seeds "
                           f"{cal[0].seed}..{cal[-1].seed}")  # fmt: skip
        settings = {"paper": paper_setting(base), base_name: base}
        inputs = [JobInput(j, settings, tuple(threshold_scales), base_name) for j in jobs]
        outputs = run(run_job, inputs)
    rows = [r for o in outputs for r in o.rows]
    trade = [r for o in outputs for r in o.tradeoff]
    wall_s = time.perf_counter() - start
    job_cpu_s = sum(o.cpu_s for o in outputs)
    w = config.windows
    info = {
        "cells": len(cells),
        "seeds per cell": seeds,
        "simulated tests": len(jobs),
        "test": f"{config.duration_s:g} s after ignition at {config.rate_hz:g} Hz "
        f"(ignition at {config.ignition_s:g} s file time)",
        "failure onset": f"{config.onset:g} s after ignition",
        "operating points": (
            f"one per test, Pc uniform in {PC_RANGE_BAR} bar, MR uniform in {MR_RANGE}"
            if config.spread_operating_point
            else f"all tests at Pc {NOMINAL_POINT.pc_bar:g} bar, MR {NOMINAL_POINT.mr:g}"
        ),
        "windows": f"nominal [{w.nominal[0]:g}, {w.nominal[1]:g}) s, failure "
        f"[{w.failure[0]:g}, {w.failure[1]:g}) s (test time)"
        if w.failure
        else "",
        f"setting '{base_name}'": f"{base_source} [{diag.settings_hash(base)}]",
        "setting 'paper'": f"lambda = 2, delta = noise sigma, no persistence "
        f"[{diag.settings_hash(settings['paper'])}]",
        "trade-off threshold scales": ", ".join(f"{v:g}" for v in threshold_scales),
        "workers": scheduler or (workers if workers is not None else default_workers()),
        "wall time": f"{wall_s:.1f} s (CPU time in the scored jobs: {job_cpu_s:.1f} s)",
    }
    return BenchmarkResult(
        results_frame(rows, RESULT_COLUMNS),
        results_frame(trade, TRADEOFF_COLUMNS),
        info,
        wall_s,
        job_cpu_s,
    )


def write_benchmark(out_dir: str | Path, result: BenchmarkResult) -> list[Path]:
    """Write ``results.csv``, ``tradeoff.csv``, ``summary.md`` and the plots into ``out_dir``."""
    return write_report(Path(out_dir), result.results, result.tradeoff, result.info)
