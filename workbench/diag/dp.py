"""DP: CUSUM on the orifice pressure drop against the orifice law with the measured flow.

The PI relation ``y = h c`` with ``y = q`` and ``h = q^0.125 sqrt(P1 - P2)`` (paper Eq. 6 in
steady state) predicts the pressure drop the measured flow needs::

    dp_pred = (q / (c q^0.125))^2 = q^1.75 / c^2        [Pa]

and the residual is ``r = (P1 - P2) - dp_pred`` [Pa], tested by the CUSUM of paper Eq. 12. An
obstruction of the orifice (c falls) makes ``r`` positive, a leak upstream of the flowmeter's
reading or an eroded passage negative. Unlike PI, nothing is identified on line: ``c`` is
the nominal orifice parameter (the campaign's a-priori ``c0`` or the least-squares c of the
nominal tests), so the residual answers at once, with the noise of one sample.

Opt-in (not in the default set): a settings file enables it with a ``[DP]`` table (its
branches start from their defaults), or ``default_settings(diagnosers=[..., "DP"])``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
from numba import njit

from workbench.diag import kernels as k
from workbench.diag.base import NominalBranch
from workbench.diag.cusum import CUSUM_STATE
from workbench.diag.engine import KernelDiagnoser
from workbench.diag.settings_base import (
    NOMINAL_DP_PA,
    NOMINAL_FLOW_KG_S,
    POSITIVE,
    SIGMA_P_PA,
    CusumSettings,
    num,
)
from workbench.diag.slots import Block, Layout

__all__ = ["DP", "DPSettings"]

DP_PRM = k.with_cusum("DP parameters", Block("dp", ("c",)))
P_C = DP_PRM["c"]
DP_X = Layout("DP state", Block("dp", ("t_last", "dp_pred")), CUSUM_STATE)
X_TLAST, X_PRED = DP_X.indices("t_last", "dp_pred")
X_CUSUM = DP_X.offset("cusum")


@njit(cache=True, nogil=True)
def dp_init(state: np.ndarray, prm: np.ndarray) -> None:
    state[:] = 0.0
    state[X_TLAST] = np.nan


@njit(cache=True, nogil=True)
def dp_step(
    state: np.ndarray, prm: np.ndarray, t: float, q: float, p1: float, p2: float, out: np.ndarray
) -> None:
    """One sample: flow q [kg/s], pressures p1, p2 [Pa], test time t [s]."""
    dt = 0.0 if math.isnan(state[X_TLAST]) else t - state[X_TLAST]
    state[X_TLAST] = t
    armed = prm[k.P_START] <= t < prm[k.P_STOP]
    dp = p1 - p2
    out[k.OUT_X1] = dp
    out[k.OUT_X1VAR] = q
    r = np.nan
    if math.isnan(q) or math.isnan(dp):
        status = k.MISSING
    else:
        qq = max(q, 0.0)
        q8 = math.sqrt(math.sqrt(math.sqrt(qq)))  # q^0.125
        g = prm[P_C] * q8
        state[X_PRED] = (qq / g) ** 2  # dp_pred = (q / (c q^0.125))^2
        r = dp - state[X_PRED]
        status = k.NO_ROOT if p1 <= p2 else k.OK
    if not armed:
        k.cusum_warm(out, state, X_CUSUM)
    elif status != k.OK:
        k.cusum_hold(out, state, X_CUSUM, status)
    else:
        k.cusum_advance(out, state, X_CUSUM, prm, r, dt)
    out[k.OUT_EST] = state[X_PRED]
    out[k.OUT_VAR] = np.nan
    out[k.OUT_RES] = r
    out[k.OUT_NORM] = r / prm[k.P_SIGMA]


@njit(cache=True, nogil=True)
def dp_run(
    state: np.ndarray,
    prm: np.ndarray,
    t: np.ndarray,
    q: np.ndarray,
    p1: np.ndarray,
    p2: np.ndarray,
    out: np.ndarray,
) -> None:
    buf = np.empty(k.N_OUT)
    for i in range(t.size):
        dp_step(state, prm, t[i], q[i], p1[i], p2[i], buf)
        k.store_column(out, i, buf)


@dataclass(frozen=True)
class DPSettings(CusumSettings):
    """DP: residual = measured P1 - P2 minus the orifice law's drop for the measured q [Pa]."""

    c: float = num(9.6e-4, POSITIVE)  # orifice parameter [kg^0.875 s^-0.875 Pa^-0.5]


class DP(KernelDiagnoser[DPSettings]):
    name: ClassVar[str] = "DP"
    signals = ("Q", "P1", "P2")
    settings_type = DPSettings
    default_on = False
    measured_signal = None
    estimate_name = "dP"
    estimate_unit = "Pa"
    extra_names = ("dp_measured", "q")
    n_state = DP_X.size
    prm_layout = DP_PRM
    step_kernel = dp_step
    run_kernel = dp_run

    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> DPSettings:
        q = NOMINAL_FLOW_KG_S[section]
        # residual noise: both pressure sensors and the flow through d(dp)/dq = 1.75 dp / q
        sigma = math.hypot(math.sqrt(2.0) * SIGMA_P_PA, 1.75 * NOMINAL_DP_PA * 0.005)
        return DPSettings(
            c=q**0.875 / math.sqrt(NOMINAL_DP_PA), sigma=sigma, sigma_lr=sigma, delta=sigma
        )

    @classmethod
    def calibrate(cls, current: DPSettings, nominal: NominalBranch) -> DPSettings:
        """``c``: the campaign's a-priori ``c0``, else the least-squares c of the nominal tests."""
        return replace(current, c=float(nominal.reference.get("c0", nominal.orifice_c)))

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        prm[P_C] = self.settings.c
        return prm

    def _init_state(self) -> None:
        dp_init(self._state, self._prm)
