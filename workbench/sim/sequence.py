"""Firing sequence (file time, s): water on at 0, ignition, ramp, steady state, shutdown.

* water: the supply valve opens at ``t = 0`` over ``water_ramp_s``; supply pressure
  ``Ps = Pd + (P_supply - Pd) s((t - 0) / water_ramp_s)``;
* combustion: the GOX and GH2 control valves open from ignition over ``ignition_ramp_s``
  (steady state from about ignition + 3 s once the wall nodes settle) and close from the shutdown
  time over ``shutdown_ramp_s``; the dome regulators hold their set pressures throughout.

``s(u) = 3u^2 - 2u^3`` on [0, 1] (smoothstep), 0 before, 1 after.
"""

from __future__ import annotations

from numba import njit

__all__ = ["smoothstep", "valve_opening", "supply_pressure_pa"]


@njit(cache=True)
def smoothstep(u: float) -> float:
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


@njit(cache=True)
def valve_opening(
    t_s: float, ignition_s: float, ramp_s: float, shutdown_s: float, shutdown_ramp_s: float
) -> float:
    """Share of the feed valves' section open at file time ``t_s`` [-]."""
    return smoothstep((t_s - ignition_s) / ramp_s) * (
        1.0 - smoothstep((t_s - shutdown_s) / shutdown_ramp_s)
    )


@njit(cache=True)
def supply_pressure_pa(t_s: float, supply_pa: float, drain_pa: float, ramp_s: float) -> float:
    """Regulated water supply pressure at file time ``t_s`` [Pa]."""
    return drain_pa + (supply_pa - drain_pa) * smoothstep(t_s / ramp_s)
