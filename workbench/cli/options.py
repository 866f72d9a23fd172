"""Command-line options shared by several commands (one definition, one help text)."""

from __future__ import annotations

from typing import Annotated, Any

import typer

__all__ = [
    "Force",
    "output_option",
    "Format",
    "FORMATS",
    "Workers",
    "Scheduler",
    "MAX_WORKERS",
    "MAX_SAMPLES",
    "check_workers",
    "check_timing",
    "check_format",
]

#: Most local worker processes a command starts.
MAX_WORKERS = 256
#: Most samples per channel of one simulated test (duration x rate).
MAX_SAMPLES = 10_000_000

#: ``--force``: replace what a command would otherwise refuse to overwrite.
Force = Annotated[
    bool, typer.Option("--force", help="Replace existing outputs (refused otherwise).")
]

#: ``--format``: how tables are printed (``csv`` and ``json`` in SI units, for scripts).
FORMATS = ("table", "csv", "json")
Format = Annotated[
    str,
    typer.Option(
        "--format",
        metavar="table|csv|json",
        help="table: for reading, display units; csv or json: for scripts, SI units "
        "named per field.",
    ),
]


def output_option(help: str, *aliases: str) -> Any:
    """``-o/--output PATH``: every command names its output this way; ``aliases`` are old
    spellings kept for scripts (``--out``, ``--rrd``), accepted but not shown in the help."""
    return typer.Option("-o", "--output", *aliases, metavar="PATH", help=help)


def check_format(fmt: str) -> str:
    """``--format`` is one of :data:`FORMATS`."""
    from workbench.errors import WorkbenchError

    if fmt not in FORMATS:
        raise WorkbenchError(None, f"--format {fmt}: choose {', '.join(FORMATS)}")
    return fmt


#: ``--workers K``: local Dask worker processes for commands that fan jobs out.
Workers = Annotated[
    int | None,
    typer.Option(
        help="Local Dask worker processes (default: by size, serial unless the jobs are worth "
        "starting one per core; 0: serial)."
    ),
]

#: ``--scheduler tcp://HOST:PORT``: an existing Dask cluster instead of a local one.
Scheduler = Annotated[
    str | None,
    typer.Option(metavar="tcp://HOST:PORT", help="Use an existing Dask cluster at this address."),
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
