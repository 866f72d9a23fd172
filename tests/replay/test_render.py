"""tools/render_replay.py renders a replay in the real (headless) Rerun viewer."""

from __future__ import annotations

import glob
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import fake_analyse, write_campaign

from workbench.replay.run import SettingsRun, open_source, write_replay

ROOT = Path(__file__).resolve().parents[2]
HAS_VULKAN = bool(glob.glob("/usr/share/vulkan/icd.d/*.json"))


@pytest.mark.skipif(
    not HAS_VULKAN,
    reason="no Vulkan driver for the headless viewer (Debian: apt-get install mesa-vulkan-drivers)",
)
def test_render_replay_saves_a_picture(tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    camp = write_campaign(tmp_path / "camp", n_tests=2)
    rrd = tmp_path / "camp.rrd"
    write_replay(
        rrd, open_source(camp), [SettingsRun("A", "a.toml", 1.0)], fake_analyse, active="T02/V2"
    )
    png = tmp_path / "shot.png"
    # the viewer installed with this interpreter (the venv's bin/, activated or not)
    viewer = Path(sys.executable).parent / "rerun"
    assert viewer.is_file(), f"no rerun viewer beside {sys.executable}"
    env = dict(os.environ, PATH=os.defpath)  # not found through an activated venv's PATH
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "render_replay.py"),
            str(rrd),
            str(png),
            "--time",
            "1.6",
            "--port",
            "9897",
            "--settle",
            "4",
            "--viewer",
            str(viewer),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=900,  # a cap above the tool's own wait for the recording (--load-timeout 300)
    )
    assert done.returncode == 0, done.stderr[-2000:]
    image = mpimg.imread(png)
    assert image.shape[:2] == (1080, 1920)
    # plots were drawn: many distinct colours, not a blank or loading screen
    colours = np.unique((image[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 500
    # the flag lanes are drawn: the lane colours of "ok" and "ALARM" (which the viewer shows
    # at about 78 % brightness) cover many pixels
    rgb = (image[..., :3] * 255).astype(int)
    for colour in ((0x4C, 0xAF, 0x50), (0xEF, 0x53, 0x50)):
        near = np.abs(rgb - 0.78 * np.array(colour)).sum(axis=-1) < 30
        assert near.sum() > 5000, colour
