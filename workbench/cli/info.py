"""``workbench info PATH...``: what campaign folders, test files or ``.rrd`` recordings hold."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from workbench.cli.options import Format, check_format

if TYPE_CHECKING:
    from workbench.replay.describe import RrdDescription


def info(
    paths: Annotated[
        list[Path],
        typer.Argument(help="Campaign folders, test files or .rrd recordings (one or more)."),
    ],
    require: Annotated[
        list[str] | None,
        typer.Option("--require", "-r", help="A channel that must be present (repeatable)."),
    ] = None,
    fmt: Format = "table",
) -> None:
    """Show what campaign folders, test files or .rrd recordings hold: tests, duration, sample
    rate, channels (range in display units, % missing) and ground truth; for a .rrd its
    recordings, tests, settings and provenance."""
    from rich.console import Console

    from workbench.cli.info_view import campaign_view, rrd_view, test_view
    from workbench.info import Description, describe

    check_format(fmt)
    required = tuple(require or ())

    def read(path: Path) -> Description | RrdDescription:
        if path.suffix.lower() != ".rrd":
            return describe(path, required=required)
        from workbench.replay.describe import describe_rrd  # only for recordings

        return describe_rrd(path)

    # everything is read before anything is shown: a bad path is one line, exit 2
    found = [read(p) for p in paths]
    if fmt != "table":
        from workbench.cli import tables

        typer.echo(tables.render(tables.info_rows(found), fmt), nl=False)
        return
    console = Console(width=max(Console().width, 120), highlight=False)
    for k, d in enumerate(found):
        if k:
            console.print()
        if not isinstance(d, Description):
            rrd_view(console, d)
        elif d.campaign is not None:
            campaign_view(console, d)
        else:
            test_view(console, d)
