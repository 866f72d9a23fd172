"""Supply pressure seen by every branch: a cross-branch mass and momentum balance.

All branches draw from one regulated supply through their inlet line (flowmeter included):
``P_supply = P1 + k Q|Q|`` with ``k`` of each branch identified on nominal tests. Each branch
gives its own estimate ``e_b = P1_b + k_b Q_b|Q_b|``; the residual is that estimate against the
median of the other branches', ``r = e_b - median_{j != b} e_j`` [Pa], which does not move
when the supply pressure does. Noise ``sigma_r^2 ~ sigma_P1^2 + (2 k Q sigma_Q)^2`` plus the
median's. Moved by P1 (+) and the flowmeter (+) of the branch; not by its leak or obstruction
(the inlet line law still holds) and hardly by another branch's fault (median).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.sensor import base as b
from workbench.diag.sensor.relation import RelationCheck
from workbench.record import TestRecord

__all__ = ["SupplyCheck"]

_K0 = b.N_RELATION_P  # k of every branch, own branch first


@njit(cache=True, nogil=True)
def supply_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    n = x.shape[0] // 2
    others = np.empty(n - 1)
    m = 0
    for j in range(1, n):
        p1, q = x[2 * j], x[2 * j + 1]
        if not (np.isnan(p1) or np.isnan(q)):
            others[m] = p1 + prm[_K0 + j] * q * abs(q)
            m += 1
    r, status = np.nan, b.OK
    if np.isnan(x[0]) or np.isnan(x[1]) or m < 2:
        status = b.MISSING
    else:
        # r = P1 + k Q|Q| - median of the other branches' supply estimates
        r = x[0] + prm[_K0] * x[1] * abs(x[1]) - np.median(others[:m])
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
        return [self.settings.relation(self.name, s).constant for s in self.order()]

    def available(self, record: TestRecord) -> bool:
        own = all(branch_channel(self.section, s) in record for s in ("P1", "Q"))
        others = sum(all(branch_channel(s, g) in record for g in ("P1", "Q"))
                     for s in self.order()[1:])  # fmt: skip
        return own and others >= 2
