"""Heat paths of one section: gas -> wall node -> cavity-2 water (paper Eq. 7-8).

Gas side (Bartz-like scaling, fuel-rich near-wall layer)::

    Q_g = h_g A_g (T_gw - T_w),   h_g A_g = (h_g A_g)_ref ((Pc - P_amb)/(Pc_ref - P_amb))^0.8
    T_gw = T_ad(f_w MR)                       near-wall mixture ratio f_w MR (f_w < 1)

Water side (paper Eq. 7, film coefficient scaling with the flow as Dittus-Boelter, q^0.8)::

    Q_w = h_w / (1 + h_w dx / k_wall) S (T_w - T_2),   h_w = h_w,nom (q / q_nom)^n_w    n_w = 0.8

The exponents are per-branch parameters (``BranchParams.gas_exponent``, ``water_exponent``):
0.8 in the a-priori bench, drawn otherwise by the ``bench-like`` profile.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["wall_ua", "gas_ha"]

_Q_EPS = 1.0e-3  # kg/s, keeps (q^2 + eps^2)^0.4 smooth through zero flow


@njit(cache=True)
def wall_ua(q_kg_s: float, q_nom: float, h_nom: float, dx_over_k: float, s_m2: float, n_w: float):
    """Wall-to-water conductance ``UA`` [W/K] of Eq. 7 and its derivative d(UA)/dq; the film
    coefficient scales as ``q^n_w`` (0.8: Dittus-Boelter)."""
    s = math.sqrt(q_kg_s * q_kg_s + _Q_EPS * _Q_EPS)
    h_w = h_nom * (s / q_nom) ** n_w
    dh_dq = n_w * h_w / s * (q_kg_s / s)
    denom = 1.0 + h_w * dx_over_k
    ua = h_w / denom * s_m2
    dua_dh = s_m2 / (denom * denom)
    return ua, dua_dh * dh_dq


@njit(cache=True)
def gas_ha(
    pc_pa: float, pc_ref_pa: float, ambient_pa: float, ha_ref_w_k: float, n_g: float
) -> float:
    """Gas-side conductance ``h_g A`` [W/K], proportional to the chamber over-pressure^n_g
    (0.8: Bartz)."""
    x = (pc_pa - ambient_pa) / (pc_ref_pa - ambient_pa)
    if x <= 0.0:
        return 0.0
    return ha_ref_w_k * x**n_g
