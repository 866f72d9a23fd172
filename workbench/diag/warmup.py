"""The first run after an install or an update compiles the pipeline's kernels (numba, cached
on disk beside the sources): say so, say for how long, and do it once.

:func:`ensure_compiled` runs the whole pipeline on a tiny synthetic test, which compiles
exactly the kernels an analysis uses (not the simulator's), then leaves a stamp in the
kernels' cache folder. The stamp names the kernel sources' sizes and times: after an update
of any of them, numba recompiles, and the message comes back.
"""

from __future__ import annotations

import hashlib
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

__all__ = ["ensure_compiled", "kernels_stamp", "preload"]

_DONE = False
_PRELOADED = False


def _sources() -> list[Path]:
    here = Path(__file__).resolve().parent
    return sorted([*here.glob("*.py"), *(here / "sensor").glob("*.py")])


def kernels_stamp() -> Path:
    """The stamp file: in the kernels' cache folder, named after their sources' state."""
    h = hashlib.sha1()
    for p in _sources():
        st = p.stat()
        h.update(f"{p.name}:{st.st_size}:{st.st_mtime_ns};".encode())
    return Path(__file__).resolve().parent / "__pycache__" / f"kernels-{h.hexdigest()[:16]}.ok"


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def preload() -> None:
    """When this install's kernels are compiled, load them from numba's cache in a background
    thread while the command imports and reads its inputs (the cache loads spend their time in
    LLVM, outside the GIL); once per process. Costs nothing when they are not compiled yet."""
    global _PRELOADED
    if _PRELOADED or not kernels_stamp().exists():
        return
    _PRELOADED = True
    threading.Thread(target=_analyse_tiny_test, name="kernels", daemon=True).start()


def ensure_compiled(say: Callable[[str], None] = _say) -> float | None:
    """Compile the pipeline's kernels if this install has not yet: the seconds it took, or
    None when they were already compiled (checked once per process)."""
    global _DONE
    if _DONE:
        return None
    _DONE = True
    stamp = kernels_stamp()
    if stamp.exists():
        preload()
        return None
    say(
        "compiling the diagnosers' kernels: once after an install or an update "
        "(about half a minute); later runs load them from the cache"
    )
    start = time.perf_counter()
    _analyse_tiny_test()
    seconds = time.perf_counter() - start
    say(f"kernels compiled in {seconds:.0f} s")
    try:
        stamp.parent.mkdir(exist_ok=True)
        for old in stamp.parent.glob("kernels-*.ok"):
            old.unlink(missing_ok=True)
        stamp.write_text(f"{seconds:.1f} s\n")
    except OSError:  # a read-only install: numba then caches elsewhere, or not at all
        pass
    return seconds


def _analyse_tiny_test() -> None:
    """Every diagnoser, check and the isolation on a 40-sample test with every channel."""
    import numpy as np

    from workbench.channels import BRANCH_SIGNALS, SECTIONS, branch_channel
    from workbench.diag.pipeline import Pipeline
    from workbench.diag.sensor import default_sensor_settings
    from workbench.diag.settings import default_settings
    from workbench.record import TestRecord

    channels = [branch_channel(s, sig) for s in SECTIONS for sig in BRANCH_SIGNALS]
    channels += ["chamber.Pc", "chamber.MR"]
    t = np.arange(40) * 1e-3
    data = np.ones((len(channels), t.size))
    settings = default_settings(1000.0)
    Pipeline(settings, default_sensor_settings(settings), workers=1).analyse(
        TestRecord(t, data, channels)
    )
