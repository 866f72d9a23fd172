"""``workbench convert IN OUT``: a test file to another format, or a campaign folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from workbench.cli.options import Force


def convert(
    src: Annotated[Path, typer.Argument(metavar="IN", help="A test file or a campaign folder.")],
    dst: Annotated[
        Path,
        typer.Argument(metavar="OUT", help="Output file (format from its extension) or folder."),
    ],
    to: Annotated[
        str,
        typer.Option(
            "--to",
            metavar="mcap|parquet|csv|tdms|mf4",
            help="Format of a converted campaign's test files.",
        ),
    ] = "mcap",
    force: Force = False,
    layout: Annotated[
        str | None,
        typer.Option(
            "--layout",
            metavar="blocks|samples",
            help="MCAP layout: blocks (compact, default) or samples (one message per sample "
            "and section, for Foxglove, PlotJuggler, rerun mcap convert).",
        ),
    ] = None,
) -> None:
    """Convert a test file or a campaign folder between MCAP, Parquet, CSV, TDMS and MDF4.
    The output is written atomically and never replaces a file without --force."""
    from workbench.cli import progress
    from workbench.convert import convert_campaign, convert_file
    from workbench.sources import open_source

    if open_source(src).folder:
        with progress.work(f"converting the campaign {src.name} to {to}"):
            out = convert_campaign(src, dst, fmt=to, force=force, layout=layout)
        typer.echo(f"converted campaign {src} -> {out} ({to}); {progress.done_line()}")
    else:
        out = convert_file(src, dst, force=force, layout=layout)
        typer.echo(f"converted {src} -> {out}; {progress.done_line()}")
