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

from __future__ import annotations

from typing import Any

#: Public name -> the module defining it (imported on first use: ``workbench.evaluate.cluster``
#: is imported by every command's progress display, which must not pay for pandas).
_HOMES: dict[str, str] = {
    "CheckReport": "check",
    "check": "check",
    **{name: "metrics" for name in (
        "Windows", "alarm_events", "detection_delay", "false_detection_rate", "flag_share",
        "good_detection_rate", "lead_time", "paper_windows", "sanity_check")},
    "BenchmarkResult": "run",
    "run_benchmark": "run",
    "write_benchmark": "run",
    "BenchConfig": "scenarios",
    "Cell": "scenarios",
    "full_matrix": "scenarios",
    "parse_cells": "scenarios",
    "run_sweep": "sweep",
}  # fmt: skip


def __getattr__(name: str) -> Any:
    import importlib

    if name in _HOMES:
        return getattr(importlib.import_module(f"workbench.evaluate.{_HOMES[name]}"), name)
    raise AttributeError(f"module 'workbench.evaluate' has no attribute {name!r}")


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
