"""Render a replay .rrd in the real Rerun viewer, headless, and save PNG screenshots.

Usage::

    python tools/render_replay.py RECORDING.rrd OUT.png [--time 20.0]

The viewer opens on the recording's own blueprint (choose the tab when replaying:
``workbench replay ... --open T02/V2``). Needs a Vulkan driver: on Debian
``apt-get install -y mesa-vulkan-drivers`` (lavapipe, CPU rendering).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def render(
    rrd: Path,
    png: Path,
    *,
    time_s: float,
    port: int = 9877,
    settle_s: float = 6.0,
    width: int = 1920,
    height: int = 1080,
) -> Path:
    """Open ``rrd`` in a headless viewer, put the cursor at ``time_s``, save ``png``."""
    from rerun.experimental import ViewerClient

    os.environ.setdefault("XDG_RUNTIME_DIR", tempfile.mkdtemp())
    viewer = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True)
    try:
        viewer.open([str(rrd.resolve())])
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
    ap.add_argument("--settle", type=float, default=6.0, help="seconds to let the data load")
    args = ap.parse_args()
    out = render(args.rrd, args.png, time_s=args.time, port=args.port, settle_s=args.settle)
    print(out)


if __name__ == "__main__":
    main()
