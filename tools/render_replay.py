"""Render a replay .rrd in the real Rerun viewer, headless, and save PNG screenshots.

Usage::

    python tools/render_replay.py RECORDING.rrd OUT.png [--time 20.0] [--viewer PATH]

The viewer opens on the recording's own blueprint (choose the tab when replaying:
``workbench replay ... --open T02/V2``). The ``rerun`` viewer is the one installed next to this
Python (``sys.executable``; a venv need not be activated), else the first on ``PATH``. The time
cursor is set once the viewer has loaded the whole recording (polled, ``--load-timeout``). Needs
a Vulkan driver: on Debian ``apt-get install -y mesa-vulkan-drivers`` (lavapipe, CPU rendering).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def viewer_executable() -> str:
    """The ``rerun`` binary beside this interpreter (its venv or prefix), else on ``PATH``."""
    here = Path(sys.executable).parent / "rerun"
    if here.is_file() and os.access(here, os.X_OK):
        return str(here)
    found = shutil.which("rerun")
    if found is None:
        raise SystemExit(f"render_replay: no rerun viewer beside {sys.executable} or on PATH")
    return found


def wait_until_loaded(viewer: Any, timeout_s: float) -> None:
    """Poll the viewer until a recording is active and nothing is still loading."""
    deadline = time.monotonic() + timeout_s
    while True:
        state = viewer.get_state()
        if state.active_recording is not None and not state.loading:
            return
        if time.monotonic() > deadline:
            raise SystemExit(
                f"render_replay: the viewer had not loaded the recording after {timeout_s:g} s"
            )
        time.sleep(0.25)


def render(
    rrd: Path,
    png: Path,
    *,
    time_s: float,
    port: int = 9877,
    settle_s: float = 6.0,
    load_timeout_s: float = 300.0,
    viewer_path: str | None = None,
    width: int = 1920,
    height: int = 1080,
) -> Path:
    """Open ``rrd`` in a headless viewer, wait until it is loaded (at most ``load_timeout_s``
    [s]), put the cursor at ``time_s`` [s], let it draw for ``settle_s`` [s], save ``png``."""
    from rerun.experimental import ViewerClient

    os.environ.setdefault("XDG_RUNTIME_DIR", tempfile.mkdtemp())
    viewer = ViewerClient.spawn(
        headless=True,
        port=port,
        hide_welcome_screen=True,
        executable_path=viewer_path or viewer_executable(),
    )
    try:
        viewer.open([str(rrd.resolve())])
        wait_until_loaded(viewer, load_timeout_s)
        viewer.set_time("test_time", duration=time_s, play_state="paused")
        time.sleep(settle_s)
        png.parent.mkdir(parents=True, exist_ok=True)
        viewer.save_screenshot(str(png.resolve()))
    finally:
        viewer.quit()
    return png


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("png", type=Path)
    ap.add_argument("--time", type=float, default=0.0, help="time cursor [s, test time]")
    ap.add_argument("--port", type=int, default=9877)
    ap.add_argument("--settle", type=float, default=6.0, help="seconds to let the views draw")
    ap.add_argument(
        "--load-timeout", type=float, default=300.0, help="seconds to wait for the recording"
    )
    ap.add_argument("--viewer", help="rerun executable (default: beside this Python, or PATH)")
    args = ap.parse_args()
    out = render(
        args.rrd,
        args.png,
        time_s=args.time,
        port=args.port,
        settle_s=args.settle,
        load_timeout_s=args.load_timeout,
        viewer_path=args.viewer,
    )
    print(out)


if __name__ == "__main__":
    main()
