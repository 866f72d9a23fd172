"""Registry of commands: name -> function (each defined in its own module of this package).

The order here is the order shown by ``workbench --help``: the main job first, then the
campaign tools, the diagnosers and the benchmark.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from workbench.cli.benchmark import benchmark
from workbench.cli.calibrate import calibrate
from workbench.cli.check import check
from workbench.cli.convert import convert
from workbench.cli.diagnose import diagnose
from workbench.cli.info import info
from workbench.cli.replay import replay
from workbench.cli.simulate import simulate
from workbench.cli.sweep import sweep

COMMANDS: dict[str, Callable[..., Any]] = {
    "replay": replay,
    "info": info,
    "convert": convert,
    "simulate": simulate,
    "calibrate": calibrate,
    "diagnose": diagnose,
    "check": check,
    "sweep": sweep,
    "benchmark": benchmark,
}
