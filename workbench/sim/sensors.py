"""Sensor models: first-order lag of the temperature probes, transport delay, white noise, sensor
faults.

A first-order lag ``tau dy/dt = u - y`` is applied to the sampled true signal with the exact
discretisation for an input linear between samples (first-order hold), ``e = exp(-dt/tau)``,
``w = tau/dt (1 - e)``::

    y[k+1] = e y[k] + (1 - w) u[k+1] + (w - e) u[k]

Noise is Gaussian, 1 sigma as in :class:`~workbench.sim.params.SensorParams`, drawn channel by
channel in a fixed order from one seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.channels import SECTIONS
from workbench.record import Fault
from workbench.sim.params import BenchParams

__all__ = [
    "first_order_lag",
    "delayed",
    "signal_kind",
    "noise_sigma",
    "lag_tau_s",
    "apply_sensor_fault",
]


@njit(cache=True)
def _lag(u: np.ndarray, dt_s: float, tau_s: float) -> np.ndarray:
    # exact solution of tau y' = u - y for u linear on [t_k, t_k+1] (y starts at u[0])
    y = np.empty_like(u)
    y[0] = u[0]
    e = np.exp(-dt_s / tau_s)
    w = tau_s / dt_s * (1.0 - e)
    for k in range(u.size - 1):
        # y_k+1 = e y_k + (1 - w) u_k+1 + (w - e) u_k
        y[k + 1] = e * y[k] + (1.0 - w) * u[k + 1] + (w - e) * u[k]
    return y


def first_order_lag(u: np.ndarray, dt_s: float, tau_s: float) -> np.ndarray:
    """First-order lag with time constant ``tau_s`` [s] of samples ``u`` taken every ``dt_s``."""
    if tau_s <= 0.0:
        return np.array(u, dtype=np.float64)
    return _lag(np.ascontiguousarray(u, dtype=np.float64), float(dt_s), float(tau_s))


def delayed(y: np.ndarray, delay_samples: float) -> np.ndarray:
    """``y`` delayed by ``delay_samples`` (>= 0; linear interpolation for a fraction), the
    first value held before the start (a copy)."""
    m = int(np.floor(delay_samples))
    frac = delay_samples - m
    idx = np.arange(y.size)
    out = y[np.clip(idx - m, 0, None)]
    if frac > 1e-12:
        out = (1.0 - frac) * out + frac * y[np.clip(idx - m - 1, 0, None)]
    return np.array(out, dtype=np.float64)


def lag_tau_s(channel: str, bench: BenchParams) -> float:
    """Lag time constant of a channel's sensor [s] (0: no lag)."""
    signal = channel.split(".", 1)[1]
    if signal == "T_wall":
        return bench.sensors.wall_tc_tau_s
    if signal in ("T_in", "T_out"):
        return bench.sensors.water_probe_tau_s
    return 0.0


def signal_kind(channel: str) -> str:
    """What a channel's transducer measures: ``pressure``, ``temperature``, ``branch_flow``,
    ``feed_flow``, else the signal's own name (``MR``)."""
    section, signal = channel.split(".", 1)
    if signal in ("P1", "P2", "P", "Pc"):
        return "pressure"
    if signal.startswith("T"):
        return "temperature"
    if signal == "Q":
        return "branch_flow" if section in SECTIONS else "feed_flow"
    return signal


def noise_sigma(channel: str, bench: BenchParams, feed_nominal_kg_s: dict[str, float]) -> float:
    """Noise 1 sigma of a channel in SI units (0 for the derived MR)."""
    s = bench.sensors
    kind = signal_kind(channel)
    if kind == "pressure":
        return s.pressure_sigma_pa
    if kind == "temperature":
        return s.temperature_sigma_k
    section = channel.split(".", 1)[0]
    if kind == "branch_flow":
        return s.flow_sigma_frac * bench.branch(section).q_nom_kg_s
    if kind == "feed_flow":
        return s.flow_sigma_frac * feed_nominal_kg_s[section]
    return 0.0


def apply_sensor_fault(
    y: np.ndarray, t_s: np.ndarray, fault: Fault, rng: np.random.Generator
) -> np.ndarray:
    """The measured samples ``y`` (test time ``t_s``) with a sensor fault applied (a copy).

    * bias: ``+ intensity`` [SI unit], reached over ``transient_s`` (linear ramp);
    * drift: ``+ intensity * (t - onset)`` [SI unit / s];
    * stuck: the value read at the onset, held;
    * dropout: from the onset, each sample is missing (NaN) with probability ``intensity``
      (1.0 is a dead sensor).
    """
    out = np.array(y, dtype=np.float64)
    after = t_s >= fault.onset_s
    if fault.kind == "bias":
        ramp = np.clip((t_s - fault.onset_s) / max(fault.transient_s, 1e-12), 0.0, 1.0)
        out += fault.intensity * ramp
    elif fault.kind == "drift":
        out += fault.intensity * np.maximum(t_s - fault.onset_s, 0.0)
    elif fault.kind == "stuck":
        if after.any():
            k0 = int(np.argmax(after))
            out[after] = out[k0]
    elif fault.kind == "dropout":
        lost = rng.random(y.size) < fault.intensity
        out[after & lost] = np.nan
    else:  # pragma: no cover - kinds are validated earlier
        raise ValueError(fault.kind)
    return out
