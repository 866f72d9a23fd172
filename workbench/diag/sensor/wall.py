"""Wall thermocouple against the chamber's heat flux read off the other branches' walls.

In steady state the wall node of a branch sits between the hot gas and the cooling water
(paper Eq. 7-8): ``T_wall - T_water = Q_heat / UA``, the heat flux ``Q_heat`` set by the chamber
(``h_g(Pc)`` and the adiabatic temperature of the mixture ratio) and ``UA`` by the branch's flow.
Every branch faces the same chamber, so a change of the chamber pressure or of the mixture ratio
(a throttle step, an L1 GH2 valve obstruction) scales the wall-to-inlet rise ``x_b = T_wall_b -
T_in_b`` of every branch by nearly the same factor (an L1 raising MR from 4.5 to 6.4 on the
simulator: +17.8 % to +18.0 % on all five walls). The chamber's heat-flux index is the median
of the other branches' normalised rises, ``H = median_{j != b} x_j / k_j``, with ``k_j`` each
branch's rise learnt on the test's first armed seconds (its own operating point and sensor
offsets), and the model of the branch's nominal wall temperature is ``T_in_b + k_b H``::

    r = T_wall_b - T_in_b - k_b median_{j != b} (T_wall_j - T_in_j) / k_j       [K]

``T_in`` of every branch is low-passed (``tau_in_s``): the supply water changes slowly and its
probe noise would otherwise add to the residual's. The relation arms ``wall_settle_s`` after the
other relations (the walls are still warming when those arm). Noise ``sigma_r ~ sigma_Twall
sqrt(1 + pi / (2 (n - 1)))`` (the median of ``n - 1`` others). Moved by the branch's wall probe
(+), its T_in (-), and its own water side: a leak of cavity 1 or an outlet obstruction (+: less
water through cavity 2, a hotter wall); not by the flowmeter, the pressures, T_out, nor by the
chamber (Pc, MR, L1), which moves every wall alike.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from numba import njit

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.sensor import base as b
from workbench.diag.sensor.relation import RelationCheck
from workbench.record import TestRecord

__all__ = ["HeatingCheck", "WallCheck", "lag"]

_TAU_WALL, _TAU_IN = b.N_RELATION_P, b.N_RELATION_P + 1  # low-pass time constants [s]
_N = b.N_RELATION_X  # first state slot of the branches' blocks
_PER = 6  # per branch: T_wall lag, its time, T_in lag, its time, rise sum, rise count
_SCRATCH = 2  # per branch, after the blocks: this sample's rise, the others' ratios


@njit(cache=True, nogil=True)
def lag(state: np.ndarray, i: int, t_s: float, u: float, tau_s: float) -> None:
    """First-order lag ``y += dt / (tau + dt) (u - y)`` of ``state[i]``, its last time in
    ``state[i + 1]`` (NaN: not started); a NaN ``u`` holds it."""
    if np.isnan(u):
        return
    if np.isnan(state[i + 1]):
        state[i] = u
    else:
        dt = t_s - state[i + 1]
        state[i] += dt / (tau_s + dt) * (u - state[i])
    state[i + 1] = t_s


@njit(cache=True, nogil=True)
def median_in_place(v: np.ndarray, lo: int, m: int) -> float:
    """Median of ``v[lo:lo + m]`` (``m >= 1``), sorting that slice in place: a few values per
    sample, so an insertion sort and no allocation."""
    for i in range(lo + 1, lo + m):
        key = v[i]
        j = i - 1
        while j >= lo and v[j] > key:
            v[j + 1] = v[j]
            j -= 1
        v[j + 1] = key
    mid = lo + m // 2
    return float(v[mid]) if m % 2 == 1 else 0.5 * float(v[mid - 1] + v[mid])


@njit(cache=True, nogil=True)
def wall_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    n = x.shape[0] // 2
    learning = prm[b.R_START] <= t_s < prm[b.R_START] + prm[b.R_LEARN]
    rise = _N + _PER * n  # scratch: this sample's rise of each branch, then the others' ratios
    others = rise + n
    for j in range(n):
        s = _N + _PER * j  # [T_wall lag, its time, T_in lag, its time, rise sum, rise count]
        if t_s < prm[b.R_START]:
            state[s + 4] = 0.0
            state[s + 5] = 0.0
        lag(state, s, t_s, x[2 * j], prm[_TAU_WALL])
        lag(state, s + 2, t_s, x[2 * j + 1], prm[_TAU_IN])
        state[rise + j] = np.nan
        if not (np.isnan(state[s + 1]) or np.isnan(state[s + 3])):
            state[rise + j] = state[s] - state[s + 2]
            if learning:
                state[s + 4] += state[rise + j]
                state[s + 5] += 1.0
    m = 0
    for j in range(1, n):
        s = _N + _PER * j
        if not np.isnan(state[rise + j]) and state[s + 5] > 0.0 and state[s + 4] > 0.0:
            state[others + m] = state[rise + j] / (state[s + 4] / state[s + 5])
            m += 1
    r, status = np.nan, b.OK
    # a lost sample of the branch's own probe or inlet: MISSING (its lag carries on)
    if np.isnan(x[0]) or np.isnan(x[1]) or np.isnan(state[rise]) or m < 2 or state[_N + 5] <= 0.0:
        status = b.MISSING
    else:
        # r = T_wall - T_in - k_b median of the other branches' (T_wall - T_in) / k_j
        r = state[rise] - state[_N + 4] / state[_N + 5] * median_in_place(state, others, m)
    b.relation_tail(state, prm, t_s, r, status, out)


@njit(cache=True, nogil=True)
def wall_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        wall_step(state, prm, t[i], buf, col)
        out[:, i] = col


class WallCheck(RelationCheck):
    """The wall probe's rise over the inlet against the other branches' (module docstring)."""

    name = "wall"
    #: the probe whose rise over the inlet water is compared across branches
    probe: ClassVar[str] = "T_wall"
    involves = ("T_wall", "T_in")
    estimate_unit = "K"
    step_kernel = wall_step
    run_kernel = wall_run

    def order(self) -> tuple[str, ...]:
        return (self.section, *(s for s in SECTIONS if s != self.section))

    def inputs(self) -> tuple[str, ...]:
        return tuple(branch_channel(s, sig) for s in self.order() for sig in (self.probe, "T_in"))

    def _setup(self) -> None:
        super()._setup()
        # the walls are still warming when the other relations arm
        self._prm[b.R_START] += self.settings.general.wall_settle_s
        self.n_state = b.N_RELATION_X + (_PER + _SCRATCH) * len(SECTIONS)

    def extra_parameters(self) -> list[float]:
        g = self.settings.general
        return [g.wall_tau_s, g.wall_tau_in_s]

    def _init_state(self) -> None:
        b.relation_init(self._state)
        for j in range(len(SECTIONS)):
            self._state[_N + _PER * j + 1] = math.nan  # no sample yet
            self._state[_N + _PER * j + 3] = math.nan

    def available(self, record: TestRecord) -> bool:
        def has(sec: str) -> bool:
            return all(branch_channel(sec, s) in record for s in (self.probe, "T_in"))

        return has(self.section) and sum(has(s) for s in self.order()[1:]) >= 2


class HeatingCheck(WallCheck):
    """The water's heating ``T_out - T_in`` against the other branches': the same relation on
    the outlet probe (``Q (T_out - T_in)`` is the heat the wall passes the water, so the heating
    follows the chamber's heat flux as the wall's rise does, and the supply's drift and ripple
    change every branch's flow alike). Moved by T_out (+), T_in (-), an L2 or L3 (+); not by
    the wall probe, the flowmeter or the chamber."""

    name = "heating"
    probe = "T_out"
    involves = ("T_out", "T_in")
