"""Unit conversion to SI on load.

A unit is declared per channel (``[units]`` in ``campaign.toml`` or ``V2.P1 [bar]`` in a CSV
header). Conversion is affine: ``si = value * scale + offset``. A unit that is unknown, or of the
wrong kind for the channel (``bar`` on a temperature), is an error naming the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.errors import WorkbenchError

__all__ = ["UNITS", "to_si", "check_unit"]

#: unit -> (SI unit, scale, offset); si = value * scale + offset
UNITS: dict[str, tuple[str, float, float]] = {
    # pressure
    "Pa": ("Pa", 1.0, 0.0),
    "kPa": ("Pa", 1.0e3, 0.0),
    "MPa": ("Pa", 1.0e6, 0.0),
    "bar": ("Pa", 1.0e5, 0.0),
    "mbar": ("Pa", 1.0e2, 0.0),
    "psi": ("Pa", 6894.757293168361, 0.0),
    # temperature
    "K": ("K", 1.0, 0.0),
    "degC": ("K", 1.0, 273.15),
    "°C": ("K", 1.0, 273.15),
    # mass flow
    "kg/s": ("kg/s", 1.0, 0.0),
    "g/s": ("kg/s", 1.0e-3, 0.0),
    "kg/h": ("kg/s", 1.0 / 3600.0, 0.0),
    # time
    "s": ("s", 1.0, 0.0),
    "ms": ("s", 1.0e-3, 0.0),
    # dimensionless
    "1": ("1", 1.0, 0.0),
    "-": ("1", 1.0, 0.0),
}


def check_unit(unit: str, si: str | None, *, channel: str, path: str | Path | None) -> None:
    """Raise :class:`WorkbenchError` unless ``unit`` is known and converts to ``si``.

    ``si`` is the channel's SI unit, or ``None`` for a channel outside the contract (then any
    known unit is accepted).
    """
    if unit not in UNITS:
        known = ", ".join(UNITS)
        raise WorkbenchError(
            path, f"unknown unit {unit!r} for channel {channel!r} (known: {known})"
        )
    target = UNITS[unit][0]
    if si is not None and target != si:
        raise WorkbenchError(
            path, f"unit {unit!r} is not a unit of {si!r}, the SI unit of channel {channel!r}"
        )


def to_si(
    values: np.ndarray, unit: str, si: str | None, *, channel: str, path: str | Path | None
) -> np.ndarray:
    """``values`` in ``unit`` converted to SI, as float64 (a new array unless already SI)."""
    check_unit(unit, si, channel=channel, path=path)
    _, scale, offset = UNITS[unit]
    values = np.asarray(values, dtype=np.float64)
    if scale == 1.0 and offset == 0.0:
        return values
    return values * scale + offset
