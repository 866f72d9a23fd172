"""``workbench check``: would NEW thresholds have stopped a good test or missed an anomaly?"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from workbench.cli.options import (
    Force,
    Format,
    Scheduler,
    Workers,
    check_format,
    check_workers,
    output_option,
)


def check(
    campaign: Annotated[Path, typer.Argument(help="Campaign folder (campaign.toml + tests).")],
    settings: Annotated[Path, typer.Option("--settings", help="NEW settings TOML.")],
    against: Annotated[
        Path | None,
        typer.Option(help="CURRENT settings TOML (default: calibrated on the nominal tests)."),
    ] = None,
    rrd: Annotated[
        Path | None,
        output_option("Also write both settings side by side to this .rrd file.", "--rrd"),
    ] = None,
    force: Force = False,
    workers: Workers = None,
    scheduler: Scheduler = None,
    fmt: Format = "table",
) -> None:
    """Would NEW settings have stopped a good test or missed a fault? Every archived test is
    re-run under NEW and CURRENT; exit 0 when NEW raises no false alarm (none on a nominal
    test, none before an onset or away from the fault) and detects and isolates every
    annotated fault, 1 otherwise."""
    from workbench.errors import WorkbenchError
    from workbench.evaluate.check import check as run_check
    from workbench.evaluate.check import format_report
    from workbench.io.atomic import refuse_overwrite

    check_workers(workers)
    check_format(fmt)
    if rrd is not None:
        if rrd.suffix != ".rrd":
            raise WorkbenchError(rrd, "the --output of check must be an .rrd file")
        refuse_overwrite(rrd, force)
    from workbench.cli import progress, tables

    with progress.work("loading, calibrating CURRENT", kernels=True):
        report = run_check(
            campaign, settings, against, workers=workers, scheduler=scheduler, rrd=rrd
        )
    if fmt == "table":
        typer.echo(format_report(report))
    else:
        typer.echo(tables.render(tables.check_rows(report), fmt), nl=False)
    if rrd is not None:
        typer.echo(f"wrote {rrd}", err=fmt != "table")
    raise typer.Exit(0 if report.passed else 1)
