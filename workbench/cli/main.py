"""Entry point of the ``workbench`` command.

Each command lives in its own module of this package and is registered below. Command bodies only
call library functions and format results; heavy imports happen inside them so that
``workbench --help`` stays fast. A :class:`~workbench.errors.WorkbenchError` raised anywhere
becomes one line on standard error and exit code 2, without a traceback.
"""

from __future__ import annotations

from typing import Any

import typer
from typer.core import TyperGroup

from workbench.errors import EXIT_BAD_INPUT, WorkbenchError


class _WorkbenchGroup(TyperGroup):
    """Turns input errors into one line and exit code 2 (also under ``CliRunner``)."""

    def invoke(self, ctx: Any) -> Any:  # a click Context (typer vendors click since 0.29)
        try:
            return super().invoke(ctx)
        except WorkbenchError as e:
            typer.echo(f"workbench: error: {e}", err=True)
            ctx.exit(EXIT_BAD_INPUT)


app = typer.Typer(
    cls=_WorkbenchGroup,
    name="workbench",
    help="Health-monitoring analysis and replay workbench for the MASCOTTE water cooling circuit.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _register() -> None:
    # One line per command module; each module defines a function of the command's name.
    from workbench.cli import commands

    for name, function in commands.COMMANDS.items():
        app.command(name)(function)


_register()


def main() -> None:  # pragma: no cover - console-script shim
    app()
