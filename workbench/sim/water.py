"""Equations of one water branch (paper Eq. 1-3, 7-9), with their analytic Jacobian.

State ``x = [P1, q, P2, T2, Tw]`` (Pa, kg/s, Pa, K, K)::

    q_in   = F(Ps - P1; k_in, r_in)                         inlet line (flowmeter), algebraic
    q_leak = l q_nom sqrt((P1 - Pd)/(P1_nom - Pd))           L3 leak out of cavity 1
    q_out  = F(phi^2 (P2 - Pd); k_out, r_out)                outlet orifice, section share phi (L2)
    dP1/dt = a^2/V1 (q_in - q - q_leak)                      Eq. 1
    dq/dt  = (P1 - P2 - |q|^0.75 q / c^2) / I                Eq. 2 (Blasius) + water inertance
    dP2/dt = a^2/V2 (q - q_out)                              Eq. 3
    dT2/dt = q (T_in - T2)/(rho V2) + UA (Tw - T2)/(cp rho V2)   Eq. 9 with H of Eq. 8
    dTw/dt = (hA_g (T_gw - Tw) - UA (Tw - T2)) / C_w         lumped wall node

``F`` inverts ``dP = k q|q| + r q``. In steady state ``q^0.875 = c sqrt(P1 - P2)``: the PI and
KF-P models of the diagnosers with ``b = a^2/V2`` and ``d = b c``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workbench.sim.params import BenchParams, BranchParams
from workbench.sim.thermal import wall_ua

__all__ = ["N_BRANCH_STATES", "N_BRANCH_PARAMS", "pack_branch", "flow_from_dp", "branch_rhs"]

N_BRANCH_STATES = 5
N_BRANCH_AUX = 5  # q_in, q_leak, q_out, Q_w [W], Q_g [W]

# indices of the packed parameter vector
Q_NOM, A1, A2, K_IN, R_IN, C_OR, INERT, K_OUT, R_OUT, P1_NOM = range(10)
H_NOM, DX_K, S_EX, C_WALL, HA_REF, RHO_V2, CP = range(10, 17)
N_GAS, N_WATER = 17, 18  # exponents of the gas-side (Pc) and water-side (q) heat transfer laws
N_BRANCH_PARAMS = 19


def pack_branch(b: BranchParams, bench: BenchParams) -> np.ndarray:
    """The branch parameters as the float vector the compiled kernels read."""
    w = bench.water
    v = np.empty(N_BRANCH_PARAMS)
    v[Q_NOM] = b.q_nom_kg_s
    v[A1] = b.wave_speed_m_s**2 / b.volume1_m3
    v[A2] = b.wave_speed_m_s**2 / b.volume2_m3
    v[K_IN], v[R_IN] = b.k_in, b.r_in
    v[C_OR] = b.c_orifice
    v[INERT] = b.inertance_orifice_1_m
    v[K_OUT], v[R_OUT] = b.k_out, b.r_out
    v[P1_NOM] = b.p1_nom_pa
    v[H_NOM] = b.h_water_nom_w_m2_k
    v[DX_K] = b.wall_dx_m / b.wall_k_w_m_k
    v[S_EX] = b.s_exchange_m2
    v[C_WALL] = b.wall_heat_capacity_j_k
    v[HA_REF] = b.gas_ha_ref_w_k
    v[RHO_V2] = w.density_kg_m3 * b.volume2_m3
    v[CP] = w.cp_j_kg_k
    v[N_GAS], v[N_WATER] = b.gas_exponent, b.water_exponent
    return v


@njit(cache=True)
def flow_from_dp(dp_pa: float, k: float, r: float):
    """Flow ``q`` [kg/s] with ``dp = k q|q| + r q``, and dq/d(dp)."""
    q = (-r + math.sqrt(r * r + 4.0 * k * abs(dp_pa))) / (2.0 * k)
    if dp_pa < 0.0:
        q = -q
    return q, 1.0 / (2.0 * k * abs(q) + r)


_LEAK_EPS = 1.0e-4  # regularises sqrt(u) at u = 0 (u = P1 over-pressure / its design value)


@njit(cache=True)
def branch_rhs(x, p, ps_pa, pd_pa, t_in_k, leak_share, out_share, ha_gas_w_k, t_gas_k, f, jac, aux):
    """Fill ``f = dx/dt``, ``jac = df/dx`` and ``aux`` (q_in, q_leak, q_out, Q_w, Q_g)."""
    p1, q, p2, t2, tw = x[0], x[1], x[2], x[3], x[4]
    q_in, dqin = flow_from_dp(ps_pa - p1, p[K_IN], p[R_IN])
    u = (p1 - pd_pa) / (p[P1_NOM] - pd_pa)
    if u < 0.0:
        u = 0.0
    root = math.sqrt(u + _LEAK_EPS)
    q_leak = leak_share * p[Q_NOM] * (root - math.sqrt(_LEAK_EPS))
    dleak = 0.0
    if p1 > pd_pa:
        dleak = leak_share * p[Q_NOM] * 0.5 / root / (p[P1_NOM] - pd_pa)
    phi2 = out_share * out_share
    q_out, dqout = flow_from_dp(phi2 * (p2 - pd_pa), p[K_OUT], p[R_OUT])
    ua, dua = wall_ua(q, p[Q_NOM], p[H_NOM], p[DX_K], p[S_EX], p[N_WATER])
    aq = abs(q) ** 0.75
    inv_i = 1.0 / p[INERT]
    c2 = p[C_OR] * p[C_OR]
    heat_w = ua * (tw - t2)
    heat_g = ha_gas_w_k * (t_gas_k - tw)
    cap2 = p[CP] * p[RHO_V2]

    f[0] = p[A1] * (q_in - q - q_leak)
    f[1] = (p1 - p2 - aq * q / c2) * inv_i
    f[2] = p[A2] * (q - q_out)
    f[3] = q * (t_in_k - t2) / p[RHO_V2] + heat_w / cap2
    f[4] = (heat_g - heat_w) / p[C_WALL]

    jac[:, :] = 0.0
    jac[0, 0] = -p[A1] * (dqin + dleak)
    jac[0, 1] = -p[A1]
    jac[1, 0] = inv_i
    jac[1, 1] = -1.75 * aq / c2 * inv_i
    jac[1, 2] = -inv_i
    jac[2, 1] = p[A2]
    jac[2, 2] = -p[A2] * phi2 * dqout
    jac[3, 1] = (t_in_k - t2) / p[RHO_V2] + dua * (tw - t2) / cap2
    jac[3, 3] = -q / p[RHO_V2] - ua / cap2
    jac[3, 4] = ua / cap2
    jac[4, 1] = -dua * (tw - t2) / p[C_WALL]
    jac[4, 3] = ua / p[C_WALL]
    jac[4, 4] = (-ha_gas_w_k - ua) / p[C_WALL]

    aux[0] = q_in
    aux[1] = q_leak
    aux[2] = q_out
    aux[3] = heat_w
    aux[4] = heat_g
