"""KF-T: extended Kalman filter on the cavity-2 water temperature (paper Eq. 11).

States ``x = [T2, H]``, inputs ``q``, ``T_in``, ``T_wall``, measurement ``T_out``::

    dT2/dt = q (T_in - T2) / (rho V2) + H (T_wall - T2),   dH/dt = 0

Linear in T2 for held inputs and H, so each step is the exact exponential solution. The
residual is the innovation ``T_out_measured - T2_predicted`` [K].
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workbench.diag import kernels as k
from workbench.diag.engine import KernelDiagnoser

__all__ = ["KFT"]


class KFT(KernelDiagnoser):
    name: ClassVar[str] = "KF-T"
    signals = ("Q", "T_in", "T_wall", "T_out")
    measured_signal = "T_out"
    estimate_name = "T2"
    estimate_unit = "K"
    extra_names = ("H", "var_H")
    n_state = k.N_KF_X
    step_kernel = k.kft_step
    run_kernel = k.kft_run

    def n_params(self) -> int:
        return k.N_KFT_P

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        s = self.settings
        prm[k.P_RHOV], prm[k.P_H0], prm[k.P_VARH0] = s.rho_v2_kg, s.h0, s.var_h0
        prm[k.P_QH], prm[k.P_QHW], prm[k.P_QT] = s.qh**2, s.qh_warmup**2, s.qt**2
        prm[k.P_SIGQT], prm[k.P_SIGTIN] = s.sigma_q, s.sigma_t_in
        prm[k.P_SIGTW], prm[k.P_RTOUT] = s.sigma_t_wall, s.sigma_t_out**2
        return prm
