"""KF-T: extended Kalman filter on the cavity-2 water temperature (paper Eq. 11).

States ``x = [T2, H]``, inputs ``q``, ``T_in``, ``T_wall``, measurement ``T_out``::

    dT2/dt = q (T_in - T2) / (rho V2) + H (T_wall - T2),   dH/dt = 0

Linear in T2 for held inputs and H, so each step is the exact exponential solution. The
residual is the innovation ``T_out_measured - T2_predicted`` [K].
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
    NOMINAL_FLOW_KG_S,
    NOMINAL_VOLUME2_M3,
    NON_NEGATIVE,
    POSITIVE,
    RHO_V2_KG,
    SIGMA_T_K,
    WATER_DENSITY_KG_M3,
    ReferenceSettings,
    num,
)

__all__ = ["KFT", "KFTSettings"]


@dataclass(frozen=True)
class KFTSettings(ReferenceSettings):
    """KF-T: EKF on paper Eq. 11; residual = measured T_out - predicted T2 [K]."""

    rho_v2_kg: float = num(RHO_V2_KG, POSITIVE)  # rho V2 [kg]
    h0: float = num(1.0, NON_NEGATIVE)  # initial H [s^-1]
    var_h0: float = num(1.0, NON_NEGATIVE)  # initial variance of H [s^-2]
    # random walk of H while armed: std after one second [s^-1 s^-0.5]
    qh: float = num(3e-4, NON_NEGATIVE)
    # the same outside the arming window (H converges in start-up)
    qh_warmup: float = num(1e-2, NON_NEGATIVE)
    qt: float = num(0.05, NON_NEGATIVE)  # model error on T2: std after one second [K s^-0.5]
    sigma_q: float = num(6e-3, NON_NEGATIVE)  # flow noise std [kg/s]
    sigma_t_in: float = num(SIGMA_T_K, NON_NEGATIVE)  # T_in noise std [K]
    sigma_t_wall: float = num(SIGMA_T_K, NON_NEGATIVE)  # T_wall noise std [K]
    sigma_t_out: float = num(SIGMA_T_K, POSITIVE)  # T_out noise std [K]
    # operating point moving (chamber.Pc, when the test has it): the CUSUM is held while the
    # window-to-window change of the mean Pc exceeds op_tol, and op_holdoff_s after it
    op_window_s: float = num(0.25, POSITIVE)  # [s]
    op_tol: float = num(0.01, POSITIVE)  # relative change of Pc per window
    op_holdoff_s: float = num(4.0, NON_NEGATIVE)  # [s]


class KFT(KernelDiagnoser[KFTSettings]):
    name: ClassVar[str] = "KF-T"
    signals = ("Q", "T_in", "T_wall", "T_out")
    sees = frozenset({"L1", "L2", "L3"})
    settings_type = KFTSettings
    measured_signal = "T_out"
    estimate_name = "T2"
    estimate_unit = "K"
    extra_names = ("H", "var_H")
    n_state = k.N_KF_X
    prm_layout = k.KFT_PRM
    step_kernel = k.kft_step
    run_kernel = k.kft_run
    reference_field = "h0"
    reference_name = "H"
    optional_channels = ("chamber.Pc",)

    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> KFTSettings:
        s_t = math.sqrt(2.0) * SIGMA_T_K
        sq = 0.005 * NOMINAL_FLOW_KG_S[section]
        return KFTSettings(sigma_q=sq, sigma=s_t, sigma_lr=s_t, delta=s_t)

    @classmethod
    def calibrate(cls, current: KFTSettings, nominal: NominalBranch) -> KFTSettings:
        """``rho V2`` (the campaign's geometry, else kept), ``H0`` by least squares of the
        steady balance ``a (T_in - T2) + H (T_wall - T2) = 0``, the sensor noise sigmas."""
        ref, sig, x = nominal.reference, nominal.sigma, nominal.data
        rho_v = current.rho_v2_kg
        if "volume2_m3" in ref or "density_kg_m3" in ref:
            rho_v = ref.get("density_kg_m3", WATER_DENSITY_KG_M3) * ref.get(
                "volume2_m3", NOMINAL_VOLUME2_M3
            )
        ok = np.isfinite(x["Q"]) & np.isfinite(x["P1"]) & np.isfinite(x["P2"])
        ok &= x["P1"] > x["P2"]
        ok &= np.isfinite(x["T_in"]) & np.isfinite(x["T_out"]) & np.isfinite(x["T_wall"])
        a = np.maximum(x["Q"][ok], 0.0) / rho_v
        dw = x["T_wall"][ok] - x["T_out"][ok]
        di = x["T_in"][ok] - x["T_out"][ok]
        h0 = float(-np.dot(a * di, dw) / np.dot(dw, dw)) if np.dot(dw, dw) > 0 else current.h0
        h0 = max(h0, 1e-6)
        return replace(
            current,
            rho_v2_kg=rho_v,
            h0=h0,
            var_h0=(0.05 * h0) ** 2,
            sigma_q=sig["Q"],
            sigma_t_in=sig["T_in"],
            sigma_t_wall=sig["T_wall"],
            sigma_t_out=sig["T_out"],
        )

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        s = self.settings
        prm[k.P_RHOV], prm[k.P_H0], prm[k.P_VARH0] = s.rho_v2_kg, s.h0, s.var_h0
        prm[k.P_QH], prm[k.P_QHW], prm[k.P_QT] = s.qh**2, s.qh_warmup**2, s.qt**2
        prm[k.P_SIGQT], prm[k.P_SIGTIN] = s.sigma_q, s.sigma_t_in
        prm[k.P_SIGTW], prm[k.P_RTOUT] = s.sigma_t_wall, s.sigma_t_out**2
        prm[k.P_OPW], prm[k.P_OPTOL], prm[k.P_OPHOLD] = s.op_window_s, s.op_tol, s.op_holdoff_s
        return prm
