"""``workbench convert IN OUT``: a test file to another format, or a campaign folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def convert(
    src: Annotated[Path, typer.Argument(metavar="IN", help="A test file or a campaign folder.")],
    dst: Annotated[
        Path,
        typer.Argument(metavar="OUT", help="Output file (format from its extension) or folder."),
    ],
    to: Annotated[
        str, typer.Option("--to", help="Format of a converted campaign's test files.")
    ] = "mcap",
    force: Annotated[bool, typer.Option("--force", help="Replace OUT if it exists.")] = False,
    layout: Annotated[
        str | None,
        typer.Option(
            "--layout",
            help="MCAP layout: blocks (compact, default) or samples (one message per sample "
            "and section, for Foxglove, PlotJuggler, rerun mcap convert).",
        ),
    ] = None,
) -> None:
    """Convert between MCAP, Parquet, CSV, TDMS and MDF4 (atomic; never overwrites without
    --force)."""
    from workbench.convert import convert_campaign, convert_file
    from workbench.sources import open_source

    if open_source(src).folder:
        out = convert_campaign(src, dst, fmt=to, force=force, layout=layout)
        typer.echo(f"converted campaign {src} -> {out} ({to})")
    else:
        out = convert_file(src, dst, force=force, layout=layout)
        typer.echo(f"converted {src} -> {out}")
