"""KF-P: extended Kalman filter on the cavity-2 pressure (paper Eq. 10).

States ``x = [P2, d]``, inputs ``q``, ``P1``, measurement ``P2``::

    dP2/dt = -b q + d q^0.125 sqrt(P1 - P2),   dd/dt = 0

Discretised by exponential Euler on the local linearisation (stable and exact at equilibrium
for any sample period; the hydraulic time constant is below 1 ms). The residual is the
innovation ``P2_measured - P2_predicted`` [Pa]; the estimate reported is the prediction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from workbench.diag import kernels as k
from workbench.diag.base import NominalBranch
from workbench.diag.engine import KernelDiagnoser
from workbench.diag.settings_base import (
    B_NOM,
    NOMINAL_DP_PA,
    NOMINAL_FLOW_KG_S,
    NOMINAL_VOLUME2_M3,
    NOMINAL_WAVE_SPEED_M_S,
    NON_NEGATIVE,
    POSITIVE,
    SIGMA_P_PA,
    ReferenceSettings,
    num,
)

__all__ = ["KFP", "KFPSettings"]


@dataclass(frozen=True)
class KFPSettings(ReferenceSettings):
    """KF-P: EKF on paper Eq. 10; residual = measured P2 - predicted P2 [Pa]."""

    b: float = num(B_NOM, POSITIVE)  # a^2 / V2 [Pa s^-1 (kg/s)^-1]
    d0: float = num(3.2e6, POSITIVE)  # initial d [Pa s^-1 (kg/s)^-0.125 Pa^-0.5]
    var_d0: float = num((0.05 * 3.2e6) ** 2, NON_NEGATIVE)  # initial variance of d
    qd_rel: float = num(1e-5, NON_NEGATIVE)  # random walk of d: std of d/d0 after 1 s [s^-0.5]
    sigma_q: float = num(6e-3, NON_NEGATIVE)  # flow noise std [kg/s]
    sigma_p1: float = num(SIGMA_P_PA, NON_NEGATIVE)  # P1 noise std [Pa]
    sigma_p2: float = num(SIGMA_P_PA, POSITIVE)  # P2 noise std [Pa]


class KFP(KernelDiagnoser[KFPSettings]):
    name: ClassVar[str] = "KF-P"
    signals = ("Q", "P1", "P2")
    sees = frozenset({"L3"})
    settings_type = KFPSettings
    measured_signal = "P2"
    estimate_name = "P2"
    estimate_unit = "Pa"
    extra_names = ("d", "var_d")
    n_state = k.N_KF_X
    prm_layout = k.KFP_PRM
    step_kernel = k.kfp_step
    run_kernel = k.kfp_run
    reference_field = "d0"
    reference_name = "d"

    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> KFPSettings:
        q = NOMINAL_FLOW_KG_S[section]
        c0 = q**0.875 / math.sqrt(NOMINAL_DP_PA)
        d0 = B_NOM * c0
        s_pred = math.hypot(0.875 * 2 * NOMINAL_DP_PA * 0.005, SIGMA_P_PA)  # P2 from q, P1
        s_innov = math.hypot(s_pred, SIGMA_P_PA)
        return KFPSettings(
            d0=d0,
            var_d0=(0.05 * d0) ** 2,
            sigma_q=0.005 * q,
            sigma=s_innov,
            sigma_lr=s_innov,
            delta=s_innov,
        )

    @classmethod
    def calibrate(cls, current: KFPSettings, nominal: NominalBranch) -> KFPSettings:
        """``b = a^2 / V2`` (the campaign's geometry, else kept), ``d0 = b c`` with the
        least-squares c of the orifice law, the sensor noise sigmas."""
        ref, sig = nominal.reference, nominal.sigma
        b = current.b
        if "wave_speed_m_s" in ref or "volume2_m3" in ref:
            a_m_s = ref.get("wave_speed_m_s", NOMINAL_WAVE_SPEED_M_S)
            b = a_m_s**2 / ref.get("volume2_m3", NOMINAL_VOLUME2_M3)
        d0 = b * nominal.orifice_c
        return replace(
            current,
            b=b,
            d0=d0,
            var_d0=(0.01 * d0) ** 2,
            sigma_q=sig["Q"],
            sigma_p1=sig["P1"],
            sigma_p2=sig["P2"],
        )

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        s = self.settings
        prm[k.P_B], prm[k.P_D0], prm[k.P_VARD0] = s.b, s.d0, s.var_d0
        prm[k.P_QD] = (s.qd_rel * s.d0) ** 2  # d random-walk density [d^2 / s]
        prm[k.P_SIGQ], prm[k.P_SIGP1], prm[k.P_RP2] = s.sigma_q, s.sigma_p1, s.sigma_p2**2
        return prm
