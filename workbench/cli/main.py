"""Entry point of the ``workbench`` command.

Each command lives in its own module of this package and is registered below. Command bodies only
call library functions and format results; heavy imports happen inside them so that
``workbench --help`` stays fast. A :class:`~workbench.errors.WorkbenchError` raised anywhere,
or an :class:`OSError` (an unwritable or full output location), becomes one line on standard
error and exit code 2, without a traceback. SIGINT and SIGTERM end a command with one line and
exit code 130 / 143 once its cleanup has run (see :mod:`workbench.cli.signals`).
"""

from __future__ import annotations

import functools
import signal
from collections.abc import Callable
from typing import Any

import typer
from typer.core import TyperGroup

from workbench.cli import signals
from workbench.errors import EXIT_BAD_INPUT, WorkbenchError


def _os_error_line(e: OSError) -> str:
    """``<file>: <reason>`` for an OSError (one line, the file named when it is known)."""
    reason = e.strerror or type(e).__name__
    if e.filename is not None and e.filename2 is not None:
        return f"{e.filename} -> {e.filename2}: {reason}"
    if e.filename is not None:
        return f"{e.filename}: {reason}"
    return " ".join(str(e).split()) or reason


class _WorkbenchGroup(TyperGroup):
    """Turns input errors into one line and exit code 2, signals into one line and exit code
    128 + N (also under ``CliRunner``)."""

    def invoke(self, ctx: Any) -> Any:  # a click Context (typer vendors click since 0.29)
        try:
            if "--help" not in [*getattr(ctx, "_protected_args", ()), *ctx.args]:
                signals.quiet_library_handlers()
            return super().invoke(ctx)
        except WorkbenchError as e:
            typer.echo(f"workbench: error: {e}", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except OSError as e:
            typer.echo(f"workbench: error: {_os_error_line(e)}", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except KeyboardInterrupt as e:
            signum = e.signum if isinstance(e, signals.Interrupted) else signal.SIGINT
            typer.echo(f"workbench: {signals.describe(signum)}", err=True)
            ctx.exit(signals.exit_code(signum))


app = typer.Typer(
    cls=_WorkbenchGroup,
    name="workbench",
    help="Health-monitoring analysis and replay workbench for the MASCOTTE water cooling circuit.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _publishing(function: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command under the publication rule of :mod:`workbench.io.atomic`: its outputs
    never replace anything unless it was given ``--force``."""

    @functools.wraps(function)
    def command(*args: Any, **kwargs: Any) -> Any:
        from workbench.io.atomic import publishing

        with publishing(force=bool(kwargs.get("force", False))):
            return function(*args, **kwargs)

    return command


def _register() -> None:
    # One line per command module; each module defines a function of the command's name.
    from workbench.cli import commands

    for name, function in commands.COMMANDS.items():
        app.command(name)(_publishing(function))


_register()


def main() -> None:  # pragma: no cover - console-script shim
    signals.install()
    app()


if __name__ == "__main__":  # python -m workbench.cli.main
    main()
