"""KF-P: extended Kalman filter on the cavity-2 pressure (paper Eq. 10).

States ``x = [P2, d]``, inputs ``q``, ``P1``, measurement ``P2``::

    dP2/dt = -b q + d q^0.125 sqrt(P1 - P2),   dd/dt = 0

Discretised by exponential Euler on the local linearisation (stable and exact at equilibrium
for any sample period; the hydraulic time constant is below 1 ms). The residual is the
innovation ``P2_measured - P2_predicted`` [Pa]; the estimate reported is the prediction.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workbench.diag import kernels as k
from workbench.diag.engine import KernelDiagnoser

__all__ = ["KFP"]


class KFP(KernelDiagnoser):
    name: ClassVar[str] = "KF-P"
    signals = ("Q", "P1", "P2")
    measured_signal = "P2"
    estimate_name = "P2"
    estimate_unit = "Pa"
    extra_names = ("d", "var_d")
    n_state = k.N_KF_X
    step_kernel = k.kfp_step
    run_kernel = k.kfp_run

    def n_params(self) -> int:
        return k.N_KFP_P

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        s = self.settings
        prm[k.P_B], prm[k.P_D0], prm[k.P_VARD0] = s.b, s.d0, s.var_d0
        prm[k.P_QD] = (s.qd_rel * s.d0) ** 2  # d random-walk density [d^2 / s]
        prm[k.P_SIGQ], prm[k.P_SIGP1], prm[k.P_RP2] = s.sigma_q, s.sigma_p1, s.sigma_p2**2
        return prm
