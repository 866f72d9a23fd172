"""The end-of-replay summary: alarms per test and settings run."""

from __future__ import annotations

from rich.table import Table

from workbench.replay.run import ReplayResult

__all__ = ["summary_rows", "summary_table"]


def summary_rows(result: ReplayResult) -> list[list[str]]:
    """One row per test: id, truth, then per label the alarm count and the first alarm."""
    rows = []
    for test in result.tests:
        row = [test.test_id, test.truth]
        for label in result.labels:
            first = test.first_alarm(label)
            row.append(str(test.alarm_count(label)))
            row.append(f"{first[0]} at {first[1]:+.3f} s" if first else "-")
        rows.append(row)
    return rows


def summary_table(result: ReplayResult) -> Table:
    table = Table(title=f"alarms per test ({result.output.name})")
    table.add_column("test")
    table.add_column("truth")
    for label in result.labels:
        table.add_column(f"{label} alarms", justify="right")
        table.add_column(f"{label} first alarm")
    for row in summary_rows(result):
        table.add_row(*row)
    return table
