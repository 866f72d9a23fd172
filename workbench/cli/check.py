"""``workbench check``: would NEW thresholds have stopped a good test or missed an anomaly?"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from workbench.cli.options import Scheduler, Workers, check_workers


def check(
    campaign: Annotated[Path, typer.Argument(help="Campaign folder (campaign.toml + tests).")],
    settings: Annotated[Path, typer.Option("--settings", help="NEW settings TOML.")],
    against: Annotated[
        Path | None,
        typer.Option(help="CURRENT settings TOML (default: calibrated on the nominal tests)."),
    ] = None,
    rrd: Annotated[
        Path | None, typer.Option(help="Also write both settings side by side to this .rrd.")
    ] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing --rrd file.")] = False,
    workers: Workers = None,
    scheduler: Scheduler = None,
) -> None:
    """Re-run every archived test under NEW and CURRENT; exit 0 when NEW raises no false alarm
    (none on a nominal test, none before an onset or away from the fault) and detects and
    isolates every annotated fault, 1 otherwise."""
    from workbench.bench.check import check as run_check
    from workbench.bench.check import format_report, write_check_rrd
    from workbench.errors import WorkbenchError
    from workbench.io.atomic import refuse_overwrite

    check_workers(workers)
    if rrd is not None:
        if rrd.suffix != ".rrd":
            raise WorkbenchError(rrd, "the --rrd output must be an .rrd file")
        refuse_overwrite(rrd, force)
    report = run_check(campaign, settings, against, workers=workers, scheduler=scheduler)
    typer.echo(format_report(report))
    if rrd is not None:
        write_check_rrd(campaign, report, rrd)
        typer.echo(f"wrote {rrd}")
    raise typer.Exit(0 if report.passed else 1)
