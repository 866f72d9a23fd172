"""``workbench replay``: every diagnoser's results on Rerun timelines, saved as ``.rrd``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from workbench.cli.options import Force, output_option

#: What ``--open`` accepts besides a test id (the tab of one test's branch: ``T08/V2``).
OPEN_TABS = "overview, a test id (T08), or a test's tab: T08/V1, T08/V2, T08/combustion"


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
        Path | None, output_option("Output .rrd file (default: recordings/<campaign>.rrd).")
    ] = None,
    force: Force = False,
    serve: Annotated[
        bool, typer.Option("--serve", help="Then serve the web viewer (until Ctrl-C).")
    ] = False,
    spawn: Annotated[bool, typer.Option("--spawn", help="Then open the native viewer.")] = False,
    open_tab: Annotated[
        str | None,
        typer.Option("--open", metavar="TAB", help=f"Tab the viewer opens on: {OPEN_TABS}."),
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
            "or si (Pa, K, kg/s).",
        ),
    ] = "display",
) -> None:
    """Run every diagnoser on every branch of a campaign or a test and write a .rrd
    recording (default output: recordings/<campaign>.rrd)."""
    from workbench.diag.warmup import preload

    preload()  # the kernels load while the replay imports Rerun and reads the tests
    from rich.console import Console

    from workbench.checks import integer
    from workbench.cli import progress
    from workbench.replay.properties import UNCALIBRATED
    from workbench.replay.run import replay as run_replay
    from workbench.replay.summary import summary_table, verdict_lines

    integer(web_port, "--web-port", 1, 65535)
    integer(grpc_port, "--grpc-port", 1, 65535)
    if units not in ("display", "si"):
        from workbench.errors import WorkbenchError

        raise WorkbenchError(None, f"--units {units}: choose display or si")
    if (spawn or serve) and not force:
        existing = _existing_recording(path, output)
        if existing is not None:  # the README's rows in order: view what the main job wrote
            _view(existing, spawn, serve, bind, web_port, grpc_port)
            return
    with progress.work("loading, calibrating on the nominal tests", kernels=True) as report:
        result = run_replay(
            path,
            settings or (),
            output,
            force=force,
            progress=report.steps("replaying tests"),
            active=open_tab,
            units="si" if units == "si" else "display",
        )
    out = Console()
    out.print(summary_table(result))
    for line in verdict_lines(result):
        out.print(line, markup=False, highlight=False)
    if UNCALIBRATED in result.names:
        out.print(
            "note: no nominal test to calibrate on: the diagnosers ran on the default, "
            "uncalibrated settings (mark nominal tests in campaign.toml, or give --settings)",
            soft_wrap=True,
        )
    size_mb = result.size_bytes / 1e6
    out.print(f"wrote {result.output} ({size_mb:.1f} MB); {progress.done_line()}", soft_wrap=True)
    _view(result.output, spawn, serve, bind, web_port, grpc_port)


def _existing_recording(path: Path, output: Path | None) -> Path | None:
    """The recording ``replay PATH [-o OUTPUT]`` would write, when it already exists (said on
    stderr with its age: it is opened as it is, ``--force`` rebuilds it)."""
    import time

    from workbench.replay.run import default_output, open_source

    out = output if output is not None else default_output(open_source(path))
    if not out.is_file():
        return None
    age_min = (time.time() - out.stat().st_mtime) / 60.0
    typer.echo(f"opening the existing recording {out} (written {age_min:.0f} min ago; "
               "pass --force to rebuild it with these settings)", err=True)  # fmt: skip
    return out


def _view(rrd: Path, spawn: bool, serve: bool, bind: str, web_port: int, grpc_port: int) -> None:
    """Open ``rrd`` in the native viewer and/or serve it to the web viewer (until Ctrl-C)."""
    from workbench.replay import viewer

    if spawn:
        _spawn(rrd)
    if serve:
        from workbench.cli import signals

        viewer.serve_web(rrd, bind=bind, web_port=web_port, grpc_port=grpc_port)
        signals.raise_if_received()  # stopped by SIGINT / SIGTERM: exit 130 / 143


def _spawn(rrd: Path) -> None:
    """Open the native viewer, or say in one line why none could start (exit code 2)."""
    import subprocess

    from workbench.errors import EXIT_BAD_INPUT
    from workbench.replay import viewer

    how = f"open it on a machine with a display (rerun {rrd}) or use --serve"
    if os.name == "posix" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        why = "no display (DISPLAY and WAYLAND_DISPLAY are not set)"
    else:
        try:
            proc = viewer.spawn_viewer(rrd)
            proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            return  # still running: the viewer is up
        except OSError as e:
            why = f"the viewer could not be run ({e.strerror or e})"
        else:
            if proc.returncode == 0:
                return
            why = f"the viewer exited at once (code {proc.returncode})"
    typer.echo(f"workbench: error: no viewer could start: {why}; {how}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)
