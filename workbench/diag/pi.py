"""PI: recursive least-squares identification of the orifice parameter c (paper VI.A).

Steady-state orifice law (paper Eq. 6 with dP2/dt = 0): ``y = h c`` with ``y = q`` [kg/s] and
``h = q^0.125 sqrt(P1 - P2)``. The RLS minimises ``sum_k lambda_f^(N-k) (y_k - h_k c)^2 / r +
lambda_f^N (c - c0)^2 / v0`` with ``lambda_f = exp(-dt / memory_s)``, from the first sample
with a fresh flow. The residual is ``c - c_ref`` against the test's own reference, identified
once the branch has settled after ``General.start_s``; ``Status.WARMUP`` before (see
``docs/diagnosers.md``, "Arming and the test's reference").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from workbench.channels import branch_channel
from workbench.diag import kernels as k
from workbench.diag.base import NominalBranch
from workbench.diag.engine import KernelDiagnoser
from workbench.diag.settings_base import (
    NOMINAL_DP_PA,
    NOMINAL_FLOW_KG_S,
    POSITIVE,
    SIGMA_P_PA,
    Range,
    ReferenceSettings,
    num,
)
from workbench.record import TestRecord

__all__ = ["PI", "PISettings"]


@dataclass(frozen=True)
class PISettings(ReferenceSettings):
    """PI: RLS of c [kg^0.875 s^-0.875 Pa^-0.5]; residual c - c_ref."""

    c0: float = num(9.6e-4, POSITIVE)  # initial estimate
    v0: float = num(1e-9, POSITIVE)  # initial variance [c^2]
    c_ref: float = num(9.6e-4, POSITIVE)  # reference the identified c is compared with
    # forgetting: lambda_f = exp(-dt / memory_s) [s]; inf: no forgetting
    memory_s: float = num(2.0, Range(lo=0.0, lo_open=True, inf=True))
    sigma_y: float = num(6e-3, POSITIVE)  # flow noise std [kg/s] (RLS measurement weight)


def instant_c(window: TestRecord, section: str) -> np.ndarray:
    """The instantaneous c = q^0.875 / sqrt(P1 - P2) of a record (PI's per-sample noise)."""
    q, p1, p2 = (window[branch_channel(section, x)] for x in ("Q", "P1", "P2"))
    ok = np.isfinite(q) & np.isfinite(p1) & np.isfinite(p2) & (p1 > p2) & (q > 0)
    return np.asarray(q[ok] ** 0.875 / np.sqrt((p1 - p2)[ok]))


class PI(KernelDiagnoser[PISettings]):
    name: ClassVar[str] = "PI"
    signals = ("Q", "P1", "P2")
    sees = frozenset({"L3"})  # c is the inlet orifice: an outlet obstruction leaves it
    settings_type = PISettings
    measured_signal = None
    estimate_name = "c"
    estimate_unit = "kg^0.875 s^-0.875 Pa^-0.5"
    extra_names = ("h", "y")
    n_state = k.N_PI_X
    prm_layout = k.PI_PRM
    step_kernel = k.pi_step
    run_kernel = k.pi_run
    reference_field = "c_ref"
    reference_name = "c"
    arm_offset = k.X_PI_ARM

    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> PISettings:
        q = NOMINAL_FLOW_KG_S[section]
        c0 = q**0.875 / math.sqrt(NOMINAL_DP_PA)
        # per-sample c noise: dc/c = 0.875 dq/q - 0.5 d(dP)/dP
        sc_sample = c0 * math.hypot(0.875 * 0.005, 0.5 * math.sqrt(2) * SIGMA_P_PA / NOMINAL_DP_PA)
        # PI's sigma is the noise of the instantaneous c (the RLS residual is far smoother);
        # its long-run sigma is the same (an exponential smoother keeps the long-run variance)
        return PISettings(
            c0=c0,
            v0=(0.01 * c0) ** 2,
            c_ref=c0,
            memory_s=1.0,
            sigma_y=0.005 * q,
            sigma=sc_sample,
            sigma_lr=sc_sample,
            delta=sc_sample,
        )

    @classmethod
    def calibrate(cls, current: PISettings, nominal: NominalBranch) -> PISettings:
        """``c0 = c_ref`` = the least-squares c (or the campaign's a-priori ``c0``)."""
        c_ref = float(nominal.reference.get("c0", nominal.orifice_c))
        return replace(
            current, c0=c_ref, c_ref=c_ref, v0=(0.01 * c_ref) ** 2, sigma_y=nominal.sigma["Q"]
        )

    @classmethod
    def residual_noise(
        cls, settings: PISettings, section: str, residual: np.ndarray, windows: Sequence[TestRecord]
    ) -> float:
        """The std of the instantaneous c (the RLS residual is far smoother than its noise)."""
        return float(np.std(np.concatenate([instant_c(w, section) for w in windows])))

    @classmethod
    def long_run_lag(cls, settings: PISettings, rate_hz: float) -> int | None:
        """An exponential memory: correlation over several memory times."""
        if not math.isfinite(settings.memory_s):
            return None
        return int(5 * settings.memory_s * rate_hz)

    def parameters(self) -> np.ndarray:
        prm = super().parameters()
        s = self.settings
        prm[k.P_C0], prm[k.P_V0], prm[k.P_MEM] = s.c0, s.v0, s.memory_s
        prm[k.P_R], prm[k.P_CREF] = s.sigma_y**2, s.c_ref
        return prm

    def _init_state(self) -> None:
        k.pi_init(self._state, self._prm)
