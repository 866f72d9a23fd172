"""Display units of a replay recording: what the viewer shows, converted from SI once, at logging.

The diagnosers and the stored test data stay in SI; the recording holds the plotted values in
the units a bench engineer reads (``--units display``, the default) or in SI (``--units si``):

=========  ===========  =========================================
SI         display      conversion (``display = si * scale + offset``)
=========  ===========  =========================================
Pa         bar          scale 1e-5
K          °C           offset -273.15 (differences: scale 1)
kg/s       kg/s         water branches (about 1.2-2 kg/s)
kg/s       g/s          gas feed lines ``GH2.Q``, ``GOX.Q``: scale 1e3
c (PI)     % of c_ref   ``100 (c / c_ref - 1)``; residual ``100 r / c_ref``
=========  ===========  =========================================

All factors live in :data:`DISPLAY_UNITS` (one table, to be pointed at a shared display-unit
table later). A *level* (a measured value, an estimate) takes the offset; a *difference* (a
residual, a standard deviation) takes the scale only; a variance takes the scale squared.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["UnitMode", "DisplayUnit", "DISPLAY_UNITS", "Units", "PI_UNIT"]

UnitMode = Literal["display", "si"]

#: The SI "unit" the PI diagnoser gives its orifice parameter c.
PI_UNIT = "kg^0.875 s^-0.875 Pa^-0.5"


@dataclass(frozen=True)
class DisplayUnit:
    """``display = si * scale + offset`` for levels; ``si * scale`` for differences."""

    unit: str
    scale: float = 1.0
    offset: float = 0.0


#: SI unit (or channel name, which wins) -> display unit.
DISPLAY_UNITS: dict[str, DisplayUnit] = {
    "Pa": DisplayUnit("bar", 1e-5),
    "K": DisplayUnit("°C", 1.0, -273.15),
    "kg/s": DisplayUnit("kg/s"),
    "GH2.Q": DisplayUnit("g/s", 1e3),
    "GOX.Q": DisplayUnit("g/s", 1e3),
    "1": DisplayUnit(""),
}


@dataclass(frozen=True)
class Units:
    """The unit choice of one replay (``mode``) and its conversions."""

    mode: UnitMode = "display"

    def unit_of(self, si: str | None, channel: str | None = None) -> DisplayUnit:
        """The display unit of a quantity in SI unit ``si`` (of ``channel``, if a channel)."""
        if self.mode == "si":
            return DisplayUnit(si or "")
        if channel is not None and channel in DISPLAY_UNITS:
            return DISPLAY_UNITS[channel]
        return DISPLAY_UNITS.get(si or "", DisplayUnit(si or ""))

    def level(self, x: np.ndarray, si: str | None, channel: str | None = None) -> np.ndarray:
        """A measured or estimated value in display units (float64)."""
        u = self.unit_of(si, channel)
        x = np.asarray(x, dtype=np.float64)
        if u.scale == 1.0 and u.offset == 0.0:
            return x
        return x * u.scale + u.offset

    def difference(self, x: np.ndarray, si: str | None) -> np.ndarray:
        """A difference of two values (residual, σ) in display units (float64)."""
        u = self.unit_of(si)
        x = np.asarray(x, dtype=np.float64)
        return x if u.scale == 1.0 else x * u.scale

    def variance(self, x: np.ndarray, si: str | None) -> np.ndarray:
        """A variance in display units squared (float64)."""
        u = self.unit_of(si)
        x = np.asarray(x, dtype=np.float64)
        return x if u.scale == 1.0 else x * (u.scale * u.scale)

    def relative(self, c_ref: float) -> DisplayUnit:
        """PI's c shown relative to its reference ``c_ref``: ``100 (c / c_ref - 1)`` [%]."""
        if self.mode == "si" or not np.isfinite(c_ref) or c_ref == 0.0:
            return DisplayUnit(PI_UNIT)
        return DisplayUnit("% of c_ref", 100.0 / c_ref, -100.0)

    def label(self, si: str | None, channel: str | None = None) -> str:
        """``" [bar]"`` (empty for a dimensionless quantity)."""
        unit = self.unit_of(si, channel).unit
        return f" [{unit}]" if unit else ""
