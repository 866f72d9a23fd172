"""Command-line options shared by several commands (one definition, one help text)."""

from __future__ import annotations

from typing import Annotated

import typer

__all__ = ["Workers", "Scheduler"]

#: ``--workers K``: local Dask worker processes for commands that fan jobs out.
Workers = Annotated[
    int | None,
    typer.Option(help="Local Dask worker processes (default: one per core; 0: serial)."),
]

#: ``--scheduler tcp://HOST:PORT``: an existing Dask cluster instead of a local one.
Scheduler = Annotated[
    str | None, typer.Option(help="Use an existing Dask cluster at tcp://HOST:PORT.")
]
