"""Registry of commands: name -> function (each defined in its own module of this package)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

COMMANDS: dict[str, Callable[..., Any]] = {}

# Each command module is imported here, one line each, in the order shown by --help.
from workbench.cli.simulate import simulate  # noqa: E402, I001
COMMANDS["simulate"] = simulate
from workbench.cli.info import info  # noqa: E402, I001
COMMANDS["info"] = info
from workbench.cli.convert import convert  # noqa: E402, I001
COMMANDS["convert"] = convert
from workbench.cli.replay import replay  # noqa: E402, I001
COMMANDS["replay"] = replay
from workbench.cli.benchmark import benchmark  # noqa: E402, I001
COMMANDS["benchmark"] = benchmark
from workbench.cli.check import check  # noqa: E402, I001
COMMANDS["check"] = check
from workbench.cli.sweep import sweep  # noqa: E402, I001
COMMANDS["sweep"] = sweep
from workbench.cli.calibrate import calibrate  # noqa: E402, I001
COMMANDS["calibrate"] = calibrate
from workbench.cli.diagnose import diagnose  # noqa: E402, I001
COMMANDS["diagnose"] = diagnose
