"""``workbench info PATH``: what a campaign folder or a test file holds."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def info(
    path: Annotated[Path, typer.Argument(help="A campaign folder or one test file.")],
    require: Annotated[
        list[str] | None,
        typer.Option("--require", "-r", help="A channel that must be present (repeatable)."),
    ] = None,
) -> None:
    """Show tests, duration, sample rate, channels (SI unit, range, % missing) and ground truth."""
    from rich.console import Console

    from workbench.cli.info_view import campaign_view, test_view
    from workbench.io.info import describe

    found = describe(path, required=tuple(require or ()))
    console = Console(width=max(Console().width, 120), highlight=False)
    if found.campaign is not None:
        campaign_view(console, found)
    else:
        test_view(console, found)
