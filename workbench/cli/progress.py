"""Progress of long commands: one rich display on standard error, silent when not wanted.

A command wraps its work in :func:`work`, which yields a :class:`Reporter`::

    with progress.work("calibrating on the nominal tests") as report:
        settings = calibrate(...)           # a spinner runs meanwhile
        report.phase("running the tests")   # the spinner moves to the next phase
        results = run_jobs(...)             # Dask or serial jobs: a bar, advanced as they finish

Library code never imports this module (nor rich): it is handed plain callbacks,
``progress(done, total)`` (:meth:`Reporter.jobs`), or reaches one through
:func:`workbench.evaluate.cluster.reporting`, which :func:`work` sets up for the block.

Nothing is drawn with ``--quiet`` or when standard error is not a terminal (a pipe, a log file,
CI, the test runner), so redirected output stays exactly the command's results.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Iterator
from typing import Any

__all__ = [
    "set_quiet",
    "quiet",
    "enabled",
    "work",
    "Reporter",
    "start_clock",
    "elapsed_s",
    "done_line",
]

_quiet = False


def set_quiet(value: bool) -> None:
    """``--quiet``: no progress display for the rest of this process's command."""
    global _quiet
    _quiet = bool(value)


def quiet() -> bool:
    """Whether ``--quiet`` was given."""
    return _quiet


def enabled() -> bool:
    """A display is drawn: not ``--quiet`` and standard error is a terminal."""
    return not _quiet and sys.stderr.isatty()


class Reporter:
    """Phases (spinner lines) and counted work (bars) of one command; no-ops when disabled."""

    def __init__(self, bar: Any | None) -> None:
        self._bar = bar  # a rich.progress.Progress, or None when nothing is drawn
        self._phase: Any | None = None
        self._tasks: dict[str, Any] = {}

    def phase(self, label: str) -> None:
        """Start an open-ended step (the previous one is shown as done)."""
        if self._bar is None:
            return
        self._end_phase()
        self._phase = self._bar.add_task(label, total=None, count="")

    def _end_phase(self) -> None:
        if self._bar is not None and self._phase is not None:
            self._bar.update(self._phase, total=1, completed=1)
            self._phase = None

    def count(self, label: str, done: int, total: int) -> None:
        """``done`` of ``total`` items of the bar ``label`` (created on first use)."""
        if self._bar is None:
            return
        if label not in self._tasks:
            self._end_phase()
            self._tasks[label] = self._bar.add_task(label, total=total, count="")
        self._bar.update(self._tasks[label], completed=done, total=total, count=f"{done}/{total}")

    def jobs(self, done: int, total: int) -> None:
        """Callback for :func:`workbench.evaluate.cluster.run_jobs`: ``done`` of ``total`` jobs."""
        self.count("jobs finished", done, total)

    def steps(self, label: str) -> Any:
        """``progress(steps, total) -> steps`` for library loops that take an iterator wrapper
        (the replay's tests): each item taken advances the bar ``label``."""

        def wrap(items: Iterator[int], total: int) -> Iterator[int]:
            done = 0
            self.count(label, done, total)
            for item in items:
                yield item
                done += 1
                self.count(label, done, total)

        return wrap


def compile_kernels() -> None:
    """Compile the analysis pipeline's kernels if this install has not yet, and say so on
    standard error (:func:`workbench.diag.warmup.ensure_compiled`; silent with ``--quiet``)."""
    from workbench.diag.warmup import ensure_compiled

    def say(text: str) -> None:
        if not _quiet:
            print(f"workbench: {text}", file=sys.stderr, flush=True)

    ensure_compiled(say)


@contextlib.contextmanager
def work(label: str, *, kernels: bool = False) -> Iterator[Reporter]:
    """A progress display for the block, starting with the phase ``label``; Dask jobs run
    inside it report to its ``jobs`` bar. ``kernels``: the block analyses tests (the first
    run after an install compiles the kernels first, and says so)."""
    from workbench.evaluate.cluster import reporting

    if kernels:
        compile_kernels()

    if not enabled():
        with reporting(None):
            yield Reporter(None)
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    bar = Progress(
        SpinnerColumn(finished_text="✓"),
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.fields[count]}"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
    )
    reporter = Reporter(bar)
    with bar, reporting(reporter.jobs):
        reporter.phase(label)
        yield reporter


_started = time.perf_counter()
_pinned = False


def _process_age_s() -> float:
    """Seconds since this process started (Linux ``/proc``; 0 where it cannot be read)."""
    import os

    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime", encoding="ascii") as f:
            uptime_s = float(f.read().split()[0])
        return max(0.0, uptime_s - int(fields[19]) / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return 0.0


def start_clock(*, process: bool = False) -> None:
    """Mark the start of the command: now, or with ``process=True`` when this process started
    (the interpreter and the imports included; then later calls leave it alone)."""
    global _started, _pinned
    if process:
        _started, _pinned = time.perf_counter() - _process_age_s(), True
    elif not _pinned:
        _started = time.perf_counter()


def elapsed_s() -> float:
    """Seconds since :func:`start_clock`: the whole command, imports and calibration included."""
    return time.perf_counter() - _started


def done_line() -> str:
    """``done in 3.2 s`` (the whole command)."""
    return f"done in {elapsed_s():.1f} s"
