"""Water inlet temperature across branches.

Every branch is fed with the same supply water: ``T_in`` of a branch against the median of
the other branches', ``r = T_in_b - median_{j != b} T_in_j`` [K]; noise ``sigma_r ~ sigma_T
sqrt(1 + pi / (2 (n - 1)))``. Moved only by the T_in sensor of the branch (+).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.sensor import base as b
from workbench.diag.sensor.relation import RelationCheck
from workbench.diag.sensor.wall import median_in_place
from workbench.record import TestRecord

__all__ = ["InletCheck"]


_SCRATCH = b.N_RELATION_X  # the other branches' T_in of this sample


@njit(cache=True, nogil=True)
def inlet_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    n = x.shape[0]
    m = 0  # the other branches' T_in, in the state's scratch slots (no allocation)
    for j in range(1, n):
        if not np.isnan(x[j]):
            state[_SCRATCH + m] = x[j]
            m += 1
    r, status = np.nan, b.OK
    if np.isnan(x[0]) or m < 2:
        status = b.MISSING
    else:
        # r = T_in - median of the other branches' T_in
        r = x[0] - median_in_place(state, _SCRATCH, m)
    b.relation_tail(state, prm, t_s, r, status, out)


@njit(cache=True, nogil=True)
def inlet_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        inlet_step(state, prm, t[i], buf, col)
        out[:, i] = col


class InletCheck(RelationCheck):
    name = "inlet"
    involves = ("T_in",)
    estimate_unit = "K"
    step_kernel = inlet_step
    run_kernel = inlet_run

    def _setup(self) -> None:
        super()._setup()
        self.n_state = b.N_RELATION_X + len(SECTIONS)

    def inputs(self) -> tuple[str, ...]:
        order = (self.section, *(s for s in SECTIONS if s != self.section))
        return tuple(branch_channel(s, "T_in") for s in order)

    def available(self, record: TestRecord) -> bool:
        others = sum(branch_channel(s, "T_in") in record for s in SECTIONS if s != self.section)
        return branch_channel(self.section, "T_in") in record and others >= 2
