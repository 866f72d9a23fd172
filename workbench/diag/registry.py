"""The diagnoser registry: name -> class. Settings tables, calibration, the runner, the
benchmark's report and jobs are all derived from it; adding a diagnoser is its module and one
line here (see ``docs/new_diagnoser.md``)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from workbench.diag.base import Diagnoser
from workbench.diag.dp import DP
from workbench.diag.kfp import KFP
from workbench.diag.kft import KFT
from workbench.diag.pi import PI
from workbench.diag.redlines import Redline

__all__ = ["REGISTRY", "BASELINE", "register", "cusum_names", "default_names"]

#: Every diagnoser, in display and run order.
REGISTRY: dict[str, type[Diagnoser[Any]]] = {
    PI.name: PI,
    KFP.name: KFP,
    KFT.name: KFT,
    Redline.name: Redline,
    DP.name: DP,  # opt-in
}
#: The bench practice the model-based diagnosers' lead times are measured against.
BASELINE: str = Redline.name


def register(cls: type[Diagnoser[Any]]) -> type[Diagnoser[Any]]:
    """Add a diagnoser class (also usable as a decorator); its name must be new."""
    if cls.name in REGISTRY and REGISTRY[cls.name] is not cls:
        raise ValueError(f"diagnoser {cls.name!r} is already registered")
    REGISTRY[cls.name] = cls
    return cls


def cusum_names(names: Iterable[str] | None = None) -> tuple[str, ...]:
    """The registered diagnosers with a CUSUM (of ``names`` if given), in registry order."""
    wanted = set(REGISTRY if names is None else names)
    return tuple(n for n, cls in REGISTRY.items() if cls.has_cusum and n in wanted)


def default_names() -> tuple[str, ...]:
    """The diagnosers of the default set (run unless settings name others), in order."""
    return tuple(n for n, cls in REGISTRY.items() if cls.default_on)
