"""Water energy balance of cavity 2.

Steady state of paper Eq. 11: the heat the wall gives the water, ``rho V2 H (T_wall - T_out)``
per unit ``cp``, heats the flow: ``Q (T_out - T_in) = A (T_wall - T_out)`` with ``A = rho V2
H`` [kg/s] identified on nominal tests. Residual ``r = T_out - T_in - A (T_wall - T_out) / Q``
[K]; noise ``sigma_r^2 = (1 + A/Q)^2 sigma_Tout^2 + sigma_Tin^2 + (A/Q)^2 sigma_Twall^2 +
((T_out - T_in) sigma_Q / Q)^2``. Moved by T_out (+), T_in (-), T_wall (-), the flowmeter (+)
and a leak of cavity 1 (+: less water through cavity 2 than the flowmeter reads).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.channels import branch_channel
from workbench.diag.sensor import base as b
from workbench.diag.sensor.relation import RelationCheck

__all__ = ["EnergyCheck"]

_QMIN = b.N_RELATION_P


@njit(cache=True, nogil=True)
def energy_step(
    state: np.ndarray, prm: np.ndarray, t_s: float, x: np.ndarray, out: np.ndarray
) -> None:
    q, t_in, t_out, t_wall = x[0], x[1], x[2], x[3]
    r, status = np.nan, b.OK
    if np.isnan(q) or np.isnan(t_in) or np.isnan(t_out) or np.isnan(t_wall):
        status = b.MISSING
    elif q < prm[_QMIN]:
        status = b.NO_ROOT
    else:
        # r = T_out - T_in - A (T_wall - T_out) / Q
        r = t_out - t_in - prm[b.R_CONST] * (t_wall - t_out) / q
    b.relation_tail(state, prm, t_s, r, status, out)


@njit(cache=True, nogil=True)
def energy_run(
    state: np.ndarray, prm: np.ndarray, t: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    buf = np.empty(x.shape[0])
    col = np.empty(out.shape[0])
    for i in range(t.size):
        b.run_loop_columns(x, i, buf)
        energy_step(state, prm, t[i], buf, col)
        out[:, i] = col


class EnergyCheck(RelationCheck):
    name = "energy"
    involves = ("Q", "T_in", "T_out", "T_wall")
    estimate_unit = "K"
    step_kernel = energy_step
    run_kernel = energy_run

    def inputs(self) -> tuple[str, ...]:
        return tuple(branch_channel(self.section, s) for s in ("Q", "T_in", "T_out", "T_wall"))

    def extra_parameters(self) -> list[float]:
        return [self.settings.general.q_min_kg_s]
