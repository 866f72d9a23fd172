"""The registries of the diagnoser contract: name -> class.

:data:`REGISTRY` lists the diagnosers of a branch with a per-branch settings table; the
settings tables, calibration, the runner, the benchmark's report and jobs are all derived from
it; adding a diagnoser is its module and one line here (see ``docs/new_diagnoser.md``).
:data:`SENSOR_REGISTRY` lists the sensor checks (``workbench.diag.sensor``): diagnosers of the
same contract whose settings are one :class:`~workbench.diag.sensor.settings.SensorSettings`
per campaign, derived from the diagnoser settings; it is the sensor package's
``SENSOR_CHECKS`` (the same object), where a new check is one line. :func:`contract_classes`
is every class of the contract, both registries together."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from workbench.diag.base import Diagnoser
from workbench.diag.dp import DP
from workbench.diag.kfp import KFP
from workbench.diag.kft import KFT
from workbench.diag.pi import PI
from workbench.diag.redlines import Redline
from workbench.diag.sensor.registry import SENSOR_CHECKS

__all__ = [
    "REGISTRY",
    "SENSOR_REGISTRY",
    "BASELINE",
    "register",
    "contract_classes",
    "cusum_names",
    "default_names",
]

#: Every diagnoser, in display and run order.
REGISTRY: dict[str, type[Diagnoser[Any]]] = {
    PI.name: PI,
    KFP.name: KFP,
    KFT.name: KFT,
    Redline.name: Redline,
    DP.name: DP,  # opt-in
}
#: Every sensor check, in run order (channel checks, then the relations): the sensor
#: package's ``SENSOR_CHECKS``, read-only here.
SENSOR_REGISTRY: Mapping[str, type[Diagnoser[Any]]] = SENSOR_CHECKS
#: The bench practice the model-based diagnosers' lead times are measured against.
BASELINE: str = Redline.name


def register(cls: type[Diagnoser[Any]]) -> type[Diagnoser[Any]]:
    """Add a diagnoser class (also usable as a decorator); its name must be new (a sensor
    check's name included)."""
    if cls.name in SENSOR_REGISTRY or (cls.name in REGISTRY and REGISTRY[cls.name] is not cls):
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


def contract_classes() -> dict[str, type[Diagnoser[Any]]]:
    """Every class of the contract by name: the diagnosers, then the sensor checks (no name
    is in both)."""
    return {**REGISTRY, **SENSOR_REGISTRY}
