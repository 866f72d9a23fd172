"""Command-line options shared by several commands (one definition, one help text)."""

from __future__ import annotations

from typing import Annotated

import typer

__all__ = ["Workers", "Scheduler", "MAX_WORKERS", "MAX_SAMPLES", "check_workers", "check_timing"]

#: Most local worker processes a command starts.
MAX_WORKERS = 256
#: Most samples per channel of one simulated test (duration x rate).
MAX_SAMPLES = 10_000_000

#: ``--workers K``: local Dask worker processes for commands that fan jobs out.
Workers = Annotated[
    int | None,
    typer.Option(help="Local Dask worker processes (default: one per core; 0: serial)."),
]

#: ``--scheduler tcp://HOST:PORT``: an existing Dask cluster instead of a local one.
Scheduler = Annotated[
    str | None, typer.Option(help="Use an existing Dask cluster at tcp://HOST:PORT.")
]


def check_workers(workers: int | None) -> None:
    """``--workers`` is absent, or an integer from 0 (serial) to :data:`MAX_WORKERS`."""
    from workbench.checks import integer

    if workers is not None:
        integer(workers, "--workers", 0, MAX_WORKERS)


def check_timing(duration_s: float, rate_hz: float) -> None:
    """``--duration`` [s] and ``--rate`` [Hz] finite, positive, at most :data:`MAX_SAMPLES`."""
    from workbench.checks import in_range
    from workbench.errors import WorkbenchError

    in_range(duration_s, "--duration", 1e-3, 1e5)
    in_range(rate_hz, "--rate", 1e-3, 1e6)
    if duration_s * rate_hz > MAX_SAMPLES:
        raise WorkbenchError(
            None,
            f"--duration {duration_s:g} s at --rate {rate_hz:g} Hz is "
            f"{duration_s * rate_hz:.3g} samples per channel (at most {MAX_SAMPLES:g})",
        )
