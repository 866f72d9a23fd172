"""Settings of the sensor checks: channel noise, longest nominal hold, relation constants.

Channel noise sigmas are the calibrated ones of the diagnoser settings (KF-P's ``sigma_p1``,
``sigma_p2``, ``sigma_q`` and KF-T's ``sigma_t_in``, ``sigma_t_out``, ``sigma_t_wall``); the
relation constants and residual sigmas are identified on nominal tests by
:func:`workbench.diag.sensor.calibrate.calibrate_sensors`, or taken from the bench's nominal
table when no nominal test is at hand.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

__all__ = ["SensorGeneral", "RelationSettings", "SensorSettings", "PHYSICAL_RANGE"]

#: Physically possible values of each branch signal [SI]: a reading outside is a sensor fault.
PHYSICAL_RANGE: dict[str, tuple[float, float]] = {
    "P1": (-0.5e5, 150e5),
    "P2": (-0.5e5, 150e5),
    "Q": (-1.0, 10.0),
    "T_in": (250.0, 400.0),
    "T_out": (250.0, 450.0),
    "T_wall": (250.0, 1500.0),
}


@dataclass(frozen=True)
class SensorGeneral:
    """Design choices shared by every sensor check (see ``docs/diagnosers.md``)."""

    hold_min_s: float = 0.25  # a value held this long (fresh samples none) is stuck [s]
    hold_factor: float = 3.0  # ... or this many times the longest hold seen on nominal data
    collapse_ratio: float = 0.05  # stuck: mean squared increment below this share of 2 sigma^2
    collapse_n: float = 200.0  # fresh increments averaged (EWMA) by the variance test
    spike_k: float = 8.0  # spike: a single sample this many increment sigmas off both sides
    delta_sigma: float = 0.25  # relation CUSUM drift delta, in residual sigmas
    learn_s: float = 5.0  # relation mu0 learnt on the first armed seconds of each test [s]
    target_false_alarms: float = 0.05  # per firing, all relation CUSUMs of the bench together
    drain_pa: float = 1.0e5  # drain pressure of the outlet law [Pa]
    q_min_kg_s: float = 0.05  # below this flow the thermal balance is not evaluated [kg/s]
    wander_window_s: float = 2.0  # the nominal residual's wander: largest mean over this [s]
    wander_factor: float = 2.0  # relation delta at least this many times the nominal wander
    throttle_step_pa: float = 1.0e5  # a chamber-pressure change this large re-settles [Pa]
    settle_s: float = 3.0  # after a throttle step, relations wait this long, then re-learn [s]
    cross_tau_s: float = 0.2  # supply relation: low-pass of every branch's estimate [s]
    wall_settle_s: float = 2.0  # the wall relation arms this long after the others [s]
    wall_tau_s: float = 0.2  # wall relation: low-pass time constant of every T_wall [s]
    wall_tau_in_s: float = 1.0  # wall relation: low-pass time constant of T_in [s]


@dataclass(frozen=True)
class RelationSettings:
    """One analytical-redundancy residual on one branch: its model constant and CUSUM.

    The default block (a relation whose constants were never identified nor taken from the
    nominal table) has an infinite ``lambda``: the residual is computed, never flagged."""

    constant: float = 1.0  # c (orifice), g (outlet), A = rho V2 H (energy), k (supply), 0 (wall)
    sigma: float = 1.0  # residual std on nominal data [residual unit]
    sigma_lr: float = 1.0  # residual long-run std (autocorrelation included)
    wander: float = 0.0  # largest |mean of r - mu0| over wander_window_s on nominal tests
    between: float = 0.0  # between-test spread: RMS over the tests of each one's mean r - mu0
    delta: float = 0.25
    lambda_: float = math.inf


@dataclass(frozen=True)
class SensorSettings:
    """Everything the sensor checks need. ``noise`` and ``hold_s`` are per channel;
    ``relations`` per ``"<check>/<section>"``."""

    general: SensorGeneral = field(default_factory=SensorGeneral)
    noise: Mapping[str, float] = field(default_factory=dict)
    hold_s: Mapping[str, float] = field(default_factory=dict)
    relations: Mapping[str, RelationSettings] = field(default_factory=dict)
    source: str = "defaults"

    def sigma(self, channel: str) -> float:
        """Noise 1 sigma of ``channel`` [SI] (NaN when unknown)."""
        return float(self.noise.get(channel, math.nan))

    def hold_limit_s(self, channel: str) -> float:
        """Longest hold of ``channel`` that is not yet "stuck" [s]."""
        g = self.general
        return max(g.hold_min_s, g.hold_factor * float(self.hold_s.get(channel, 0.0)))

    def relation(self, check: str, section: str) -> RelationSettings:
        return self.relations.get(f"{check}/{section}", RelationSettings())

    def with_general(self, **changes: Any) -> SensorSettings:
        return replace(self, general=replace(self.general, **changes))
