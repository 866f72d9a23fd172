"""PI: recursive least-squares identification of the orifice parameter c (paper VI.A).

Steady-state orifice law (paper Eq. 6 with dP2/dt = 0): ``y = h c`` with ``y = q`` [kg/s] and
``h = q^0.125 sqrt(P1 - P2)``. The RLS minimises ``sum_k lambda_f^(N-k) (y_k - h_k c)^2 / r +
lambda_f^N (c - c0)^2 / v0`` with ``lambda_f = exp(-dt / memory_s)``; the residual is
``c - c_ref``. Armed from ``General.start_s`` (steady state); ``Status.WARMUP`` before.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workbench.diag import kernels as k
from workbench.diag.engine import KernelDiagnoser

__all__ = ["PI"]


class PI(KernelDiagnoser):
    name: ClassVar[str] = "PI"
    signals = ("Q", "P1", "P2")
    measured_signal = None
    estimate_name = "c"
    estimate_unit = "kg^0.875 s^-0.875 Pa^-0.5"
    extra_names = ("h", "y")
    n_state = k.N_PI_X
    step_kernel = k.pi_step
    run_kernel = k.pi_run

    def n_params(self) -> int:
        return k.N_PI_P

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        s = self.settings
        prm[k.P_C0], prm[k.P_V0], prm[k.P_MEM] = s.c0, s.v0, s.memory_s
        prm[k.P_R], prm[k.P_CREF] = s.sigma_y**2, s.c_ref
        return prm

    def _init_state(self) -> None:
        k.pi_init(self._state, self._prm)
