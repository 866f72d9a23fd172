"""The diagnostic benchmark (paper VII, Table 1), threshold checks and sweeps.

Public API::

    result = run_benchmark(seeds=10, workers=2)      # BenchmarkResult: results, tradeoff, info
    write_benchmark("benchmark", result)             # results.csv, summary.md, plots
    report = check(campaign_dir, "new.toml", "current.toml")   # CheckReport (.passed)
    summary_text, files = run_sweep(campaign_dir, None, (2, 5), (1,), "sweep")
    gd = good_detection_rate(flags, t, paper_windows(onset_s))  # pure metrics

Modules: ``metrics`` (pure functions), ``scenarios`` (the matrix), ``jobs`` (one job),
``cluster`` (serial / LocalCluster / ``--scheduler``), ``report``, ``run``, ``check``, ``sweep``.
"""

from workbench.evaluate.check import CheckReport, check
from workbench.evaluate.metrics import (
    Windows,
    alarm_events,
    detection_delay,
    false_detection_rate,
    flag_share,
    good_detection_rate,
    lead_time,
    paper_windows,
    sanity_check,
)
from workbench.evaluate.run import BenchmarkResult, run_benchmark, write_benchmark
from workbench.evaluate.scenarios import BenchConfig, Cell, full_matrix, parse_cells
from workbench.evaluate.sweep import run_sweep

__all__ = [
    "BenchConfig",
    "BenchmarkResult",
    "Cell",
    "CheckReport",
    "Windows",
    "alarm_events",
    "check",
    "detection_delay",
    "false_detection_rate",
    "flag_share",
    "full_matrix",
    "good_detection_rate",
    "lead_time",
    "paper_windows",
    "parse_cells",
    "run_benchmark",
    "run_sweep",
    "sanity_check",
    "write_benchmark",
]
