"""Registry of commands: name -> function (each defined in its own module of this package)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

COMMANDS: dict[str, Callable[..., Any]] = {}

# Each command module is imported here, one line each, in the order shown by --help.
