"""``workbench replay``: every diagnoser's results on Rerun timelines, saved as ``.rrd``."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer


def replay(
    path: Annotated[Path, typer.Argument(help="Campaign folder or one test file.")],
    settings: Annotated[
        list[Path] | None,
        typer.Option(
            "--settings",
            help="Diagnoser settings TOML; give it twice to compare A and B side by side. "
            "Default: calibrated on the campaign's nominal tests (or the defaults).",
        ),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--output",
            help="Output .rrd (default recordings/<campaign>.rrd).",
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output.")] = False,
    serve: Annotated[
        bool, typer.Option("--serve", help="Then serve the web viewer (until Ctrl-C).")
    ] = False,
    spawn: Annotated[bool, typer.Option("--spawn", help="Then open the native viewer.")] = False,
    open_tab: Annotated[
        str | None,
        typer.Option(
            "--open", help="Tab the viewer opens on: overview, <test> or <test>/<branch>."
        ),
    ] = None,
    bind: Annotated[
        str, typer.Option("--bind", help="Address the web viewer listens on with --serve.")
    ] = "127.0.0.1",
    web_port: Annotated[int, typer.Option("--web-port", help="Web viewer HTTP port.")] = 9090,
    grpc_port: Annotated[int, typer.Option("--grpc-port", help="Viewer data (gRPC) port.")] = 9876,
    units: Annotated[
        str,
        typer.Option(
            "--units",
            help="Units of the recording: display (bar, °C, kg/s, c in % of its reference) "
            "or si (Pa, K, kg/s). Default: display.",
        ),
    ] = "display",
) -> None:
    """Load a campaign or a test, run every diagnoser on every branch, write a .rrd recording."""
    from rich.console import Console

    from workbench.checks import integer
    from workbench.replay import viewer
    from workbench.replay.run import replay as run_replay
    from workbench.replay.summary import summary_table, verdict_lines

    integer(web_port, "--web-port", 1, 65535)
    integer(grpc_port, "--grpc-port", 1, 65535)
    err = Console(stderr=True)

    def progress(steps: Iterator[int], total: int) -> Iterator[int]:
        if total < 2:
            yield from steps
            return
        from rich.progress import Progress

        with Progress(console=err, transient=True) as bar:
            task = bar.add_task("replaying tests", total=total)
            for k in steps:
                yield k
                bar.advance(task)

    if units not in ("display", "si"):
        from workbench.errors import WorkbenchError

        raise WorkbenchError(None, f"--units {units}: choose display or si")
    result = run_replay(
        path,
        settings or (),
        output,
        force=force,
        progress=progress,
        active=open_tab,
        units="si" if units == "si" else "display",
    )
    out = Console()
    out.print(summary_table(result))
    for line in verdict_lines(result):
        out.print(line, markup=False, highlight=False)
    size_mb = result.size_bytes / 1e6
    out.print(f"wrote {result.output} ({size_mb:.1f} MB) in {result.seconds:.2f} s")
    if spawn:
        viewer.spawn_viewer(result.output)
    if serve:
        from workbench.cli import signals

        viewer.serve_web(result.output, bind=bind, web_port=web_port, grpc_port=grpc_port)
        signals.raise_if_received()  # stopped by SIGINT / SIGTERM: exit 130 / 143
