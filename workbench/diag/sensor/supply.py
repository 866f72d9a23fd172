"""Supply pressure seen by every branch: a cross-branch mass and momentum balance.

All branches draw from one regulated supply through their inlet line (flowmeter included):
``P_supply = P1 + k Q|Q|`` with ``k`` of each branch identified on nominal tests. Each branch
gives its own estimate ``e_b = P1_b + k_b Q_b|Q_b|``; the residual is that estimate against the
median of the other branches', ``r = e_b - median_{j != b} e_j`` [Pa], which does not move
when the supply pressure does. Noise ``sigma_r^2 ~ sigma_P1^2 + (2 k Q sigma_Q)^2`` plus the
median's. Every branch's estimate is low-passed (``cross_tau_s``, the own one alike, so the
supply's ripple still cancels) and taken about its own level on the test's learning seconds
(the branches' constant offsets: a-priori ``k``, pressure offsets): the others then agree to
within their low-passed noise, and a fault of one of them (a large leak shows the inlet
line's small laminar term) hardly moves their median. Moved by P1 (+) and the flowmeter (+)
of the branch; not by its leak or obstruction (the inlet line law still holds) and hardly by
another branch's fault (median).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.sensor import base as b
from workbench.diag.sensor.relation import RelationCheck
from workbench.diag.sensor.wall import lag, median_in_place
from workbench.record import TestRecord

__all__ = ["SupplyCheck"]

_K0 = b.N_RELATION_P  # k of every branch, own branch first, then the low-pass time constant
_LP = b.N_RELATION_X  # first state slot of the branches' blocks
_PER = 4  # per branch: low-passed estimate, its time, level sum, level count


@njit(cache=True, nogil=True)
def supply_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    n = x.shape[0] // 2
    tau = prm[_K0 + n]
    learning = prm[b.R_START] <= t_s < prm[b.R_START] + prm[b.R_LEARN]
    for j in range(n):
        s = _LP + _PER * j  # [low-passed estimate, its time, level sum, level count]
        if t_s < prm[b.R_START]:
            state[s + 2] = 0.0
            state[s + 3] = 0.0
        p1, q = x[2 * j], x[2 * j + 1]
        if not (np.isnan(p1) or np.isnan(q)):
            # each branch's supply estimate P1 + k Q|Q|, low-passed
            lag(state, s, t_s, p1 + prm[_K0 + j] * q * abs(q), tau)
            if learning:
                state[s + 2] += state[s]
                state[s + 3] += 1.0
    scratch = _LP + _PER * n  # the others' estimates of this sample (no allocation)
    m = 0
    for j in range(1, n):
        s = _LP + _PER * j
        if not np.isnan(state[s + 1]) and state[s + 3] > 0.0:
            state[scratch + m] = state[s] - state[s + 2] / state[s + 3]
            m += 1
    r, status = np.nan, b.OK
    if np.isnan(x[0]) or np.isnan(x[1]) or m < 2 or state[_LP + 3] <= 0.0:
        status = b.MISSING
    else:
        # r = P1 + k Q|Q| - median of the other branches' supply estimates, each about its
        # level on this test's learning seconds
        r = state[_LP] - state[_LP + 2] / state[_LP + 3] - median_in_place(state, scratch, m)
    b.relation_tail(state, prm, t_s, r, status, out)


@njit(cache=True, nogil=True)
def supply_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        supply_step(state, prm, t[i], buf, col)
        out[:, i] = col


class SupplyCheck(RelationCheck):
    name = "supply"
    involves = ("P1", "Q")
    estimate_unit = "Pa"
    step_kernel = supply_step
    run_kernel = supply_run

    def order(self) -> tuple[str, ...]:
        return (self.section, *(s for s in SECTIONS if s != self.section))

    def inputs(self) -> tuple[str, ...]:
        return tuple(branch_channel(s, sig) for s in self.order() for sig in ("P1", "Q"))

    def extra_parameters(self) -> list[float]:
        return [*(self.settings.relation(self.name, s).constant for s in self.order()),
                self.settings.general.cross_tau_s]  # fmt: skip

    def _setup(self) -> None:
        super()._setup()
        self.n_state = b.N_RELATION_X + (_PER + 1) * len(SECTIONS)  # + scratch

    def _init_state(self) -> None:
        b.relation_init(self._state)
        self._state[_LP + 1 : _LP + _PER * len(SECTIONS) : _PER] = math.nan  # no sample yet

    def available(self, record: TestRecord) -> bool:
        own = all(branch_channel(self.section, s) in record for s in ("P1", "Q"))
        others = sum(all(branch_channel(s, g) in record for g in ("P1", "Q"))
                     for s in self.order()[1:])  # fmt: skip
        return own and others >= 2
