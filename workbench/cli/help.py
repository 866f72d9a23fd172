"""Help pages of the ``workbench`` commands: plain metavars, defaults shown, an example each.

Typer's own help shows Python types (``<list[Path]>``, ``{path}``), cuts the command list with
"…" and hides defaults it cannot render. :class:`Command` and :func:`format_command_list`
write the pages in the usual Unix way instead::

    Usage: workbench replay [OPTIONS] PATH
    ...
      -o, --output PATH   Output .rrd (default: recordings/<campaign>.rrd).
      --web-port INT      Web viewer HTTP port.  [default: 9090]

Old option spellings kept for scripts (``--out``, ``--rrd``) are accepted but not listed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, get_args, get_origin

from typer.core import TyperCommand

__all__ = ["Command", "HIDDEN_ALIASES", "metavar", "format_command_list"]

#: Option spellings accepted for compatibility but left out of the help pages.
HIDDEN_ALIASES = frozenset({"--out", "--rrd"})

_METAVARS: dict[Any, str] = {Path: "PATH", int: "INT", float: "FLOAT", str: "TEXT"}


def metavar(param: Any) -> str:
    """``PATH``, ``INT``, ``FLOAT`` or ``TEXT`` for a typer parameter (its own metavar first)."""
    if param.metavar:
        return str(param.metavar)
    annotation = param.type_descriptor.annotation
    if get_origin(annotation) is list:
        (annotation,) = get_args(annotation)
    return _METAVARS.get(annotation, "VALUE")


def _argument_name(param: Any) -> str:
    return str(param.metavar or param.name.upper())


def _option_record(param: Any) -> tuple[str, str]:
    names = [o for o in (*param.opts, *param.secondary_opts) if o not in HIDDEN_ALIASES]
    names.sort(key=lambda o: (o.startswith("--"), o))  # -o before --output
    left = ", ".join(names)
    if not param.is_flag:
        left += f" {metavar(param)}"
    help_text = " ".join(str(getattr(param, "help", "") or "").split())
    help_text = help_text.replace(" [default:", "  [default:")
    default = param.default
    if not param.is_flag and default is not None and default != ():
        shown = ", ".join(map(str, default)) if isinstance(default, list | tuple) else default
        help_text += f"  [default: {shown}]"
    if param.multiple and "repeatable" not in help_text:
        help_text += "  (repeatable)"
    if param.required:
        help_text += "  [required]"
    return left, help_text


class Command(TyperCommand):
    """A typer command whose help page uses plain metavars and shows its example (epilog)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for param in self.params:  # arguments named in capitals, in usage lines and errors
            if param.param_type_name == "argument" and not param.metavar:
                param.metavar = str(param.name).upper()

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        pieces = ["[OPTIONS]"]
        for param in self.get_params(ctx):
            if param.param_type_name == "argument":
                name = _argument_name(param)
                name = name if param.required else f"[{name}]"
                pieces.append(name + ("..." if param.nargs != 1 else ""))
        return pieces

    def format_options(self, ctx: Any, formatter: Any) -> None:
        arguments, options = [], []
        for param in self.get_params(ctx):
            if getattr(param, "hidden", False):
                continue
            if param.param_type_name == "argument":
                text = " ".join(str(getattr(param, "help", "") or "").split())
                arguments.append((_argument_name(param), text))
            elif param.opts == ["--help"]:
                options.append(("--help", "Show this message and exit."))
            else:
                options.append(_option_record(param))
        for title, rows in (("Arguments", arguments), ("Options", options)):
            if rows:
                with formatter.section(title):
                    formatter.write_dl(rows)

    def format_epilog(self, ctx: Any, formatter: Any) -> None:
        """The example, written as is (not re-wrapped)."""
        if not self.epilog:
            return
        formatter.write_paragraph()
        formatter.write_text("Example:")
        with formatter.indentation():
            for line in self.epilog.strip().splitlines():
                formatter.write(f"{'':>{formatter.current_indent}}{line}\n")


def format_command_list(commands: list[tuple[str, Any]], formatter: Any) -> None:
    """``name  first sentence of its help`` for each command, wrapped, never cut."""
    rows = []
    for name, command in commands:
        text = " ".join((command.help or "").split())
        first = text.split(". ")[0].rstrip(".") + "."
        rows.append((name, first))
    with formatter.section("Commands"):
        formatter.write_dl(rows)
