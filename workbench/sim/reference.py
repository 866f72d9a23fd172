"""The same bench model as one explicit ODE ``dy/dt = f(t, y)``, for SciPy's ``solve_ivp``.

This is the cross-check and the speed baseline of the compiled BDF2 integrator
(:mod:`workbench.sim.integrate`): the right-hand side is built from the same component
equations (:func:`~workbench.sim.water.branch_rhs`, the feed-line and chamber laws), so any
difference between the two runs is integration error. ``y = [P_GOX, P_GH2, Pc, branch M (P1,
q, P2, T2, Tw), V1, V2, V3, T]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.channels import SECTIONS, branch_channel
from workbench.sim.combustion import (
    C_STAR_TABLE_M_S,
    MR_TABLE,
    T_AD_TABLE_K,
    chamber_rate_constant,
    interp_clamped,
)
from workbench.sim.failures import fault_table
from workbench.sim.integrate import (
    G_AMB,
    G_AT,
    G_DRAIN,
    G_LINE0,
    G_PC_REF,
    G_SUPPLY,
    G_TIN,
    G_VC,
    G_WALL_FRAC,
    G_WATER_RAMP,
    _fault_shares,
    _opening,
)
from workbench.sim.params import BenchParams, default_bench
from workbench.sim.sequence import supply_pressure_pa
from workbench.sim.simulator import SimSpec, _globals
from workbench.sim.thermal import gas_ha
from workbench.sim.water import (
    HA_REF,
    N_BRANCH_STATES,
    N_GAS,
    branch_rhs,
    flow_from_dp,
    pack_branch,
)

__all__ = ["bench_rhs", "solve_reference"]


@njit(cache=True)
def bench_rhs(t_s, y, bp, g, faults, dydt):
    """Fill ``dydt`` with the bench's time derivatives at file time ``t_s``."""
    nb = bp.shape[0]
    leak = np.empty(nb)
    out_share = np.empty(nb)
    fuel_share = _fault_shares(t_s, faults, nb, leak, out_share)
    opening = _opening(t_s, g)
    for j in range(2):
        o = G_LINE0 + 5 * j
        share = opening * (fuel_share if j == 1 else 1.0)
        # P' = RT/V (G (P_set - P) - share k_v P)
        dydt[j] = g[o] * (g[o + 1] * (g[o + 3] - y[j]) - share * g[o + 2] * y[j])
    m_ox = opening * g[G_LINE0 + 2] * y[0]
    m_f = opening * fuel_share * g[G_LINE0 + 5 + 2] * y[1]
    mr = m_ox / m_f if m_f > 1.0e-9 else 0.0
    c_star = interp_clamped(mr, MR_TABLE, C_STAR_TABLE_M_S)
    # Pc' = K (m_in - A_t (Pc - P_amb) / c*)
    dydt[2] = chamber_rate_constant(mr, g[G_VC]) * (
        m_ox + m_f - g[G_AT] * (y[2] - g[G_AMB]) / c_star
    )
    t_gas = interp_clamped(g[G_WALL_FRAC] * mr, MR_TABLE, T_AD_TABLE_K)
    ps = supply_pressure_pa(t_s, g[G_SUPPLY], g[G_DRAIN], g[G_WATER_RAMP])
    f = np.empty(N_BRANCH_STATES)
    jac = np.empty((N_BRANCH_STATES, N_BRANCH_STATES))
    aux = np.empty(5)
    for b in range(nb):
        i0 = 3 + N_BRANCH_STATES * b
        ha = gas_ha(y[2], g[G_PC_REF], g[G_AMB], bp[b, HA_REF], bp[b, N_GAS])
        branch_rhs(
            y[i0 : i0 + N_BRANCH_STATES],
            bp[b],
            ps,
            g[G_DRAIN],
            g[G_TIN],
            leak[b],
            out_share[b],
            ha,
            t_gas,
            f,
            jac,
            aux,
        )
        dydt[i0 : i0 + N_BRANCH_STATES] = f


def solve_reference(
    spec: SimSpec,
    bench: BenchParams | None = None,
    *,
    rtol: float = 1e-8,
    atol_scale: float = 1e-9,
    method: str = "BDF",
) -> dict[str, np.ndarray]:
    """Integrate ``spec`` (no noise) with ``scipy.integrate.solve_ivp`` and return sampled
    true signals ``{channel: samples}`` for P1, P2, Q, T_out, T_wall of each branch and
    ``chamber.Pc`` (the compiled integrator's truth uses the same names)."""
    from scipy.integrate import solve_ivp
    from scipy.sparse import lil_matrix

    bench = bench or default_bench()
    bp = np.stack([pack_branch(b, bench) for b in bench.branches])
    g = _globals(spec, bench)
    faults = fault_table(spec.faults, spec.ignition_s)
    nb = bp.shape[0]
    n = 3 + N_BRANCH_STATES * nb
    y0 = np.empty(n)
    comb = G_LINE0 + 3
    y0[0], y0[1], y0[2] = g[comb], g[comb + 5], g[G_AMB]
    for b in range(nb):
        i0 = 3 + N_BRANCH_STATES * b
        y0[i0 : i0 + 5] = (g[G_DRAIN], 0.0, g[G_DRAIN], g[G_TIN], g[G_TIN])
    scale = np.concatenate([[1e5, 1e5, 1e5], np.tile([1e5, 1.0, 1e5, 1.0, 1.0], nb)])
    sparsity = lil_matrix((n, n))
    sparsity[0:3, 0:3] = 1
    for b in range(nb):
        i0 = 3 + N_BRANCH_STATES * b
        sparsity[i0 : i0 + 5, i0 : i0 + 5] = 1
        sparsity[i0 : i0 + 5, 0:3] = 1

    def fun(t_s: float, y: np.ndarray) -> np.ndarray:
        dydt = np.empty_like(y)
        bench_rhs(t_s, y, bp, g, faults, dydt)
        return dydt

    t_eval = np.arange(spec.n_samples) / spec.rate_hz
    sol = solve_ivp(
        fun,
        (0.0, t_eval[-1]),
        y0,
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol_scale * scale,
        jac_sparsity=sparsity if method != "LSODA" else None,
        first_step=1e-5,
    )
    if not sol.success:  # pragma: no cover - diagnostic
        raise RuntimeError(sol.message)
    out: dict[str, np.ndarray] = {"chamber.Pc": sol.y[2]}
    for b, section in enumerate(SECTIONS):
        i0 = 3 + N_BRANCH_STATES * b
        p1 = sol.y[i0]
        ps = np.array(
            [supply_pressure_pa(t, g[G_SUPPLY], g[G_DRAIN], g[G_WATER_RAMP]) for t in t_eval]
        )
        p = bp[b]
        out[branch_channel(section, "P1")] = p1
        out[branch_channel(section, "P2")] = sol.y[i0 + 2]
        out[branch_channel(section, "Q")] = np.array(
            [flow_from_dp(dp, p[3], p[4])[0] for dp in ps - p1]
        )
        out[branch_channel(section, "T_out")] = sol.y[i0 + 3]
        out[branch_channel(section, "T_wall")] = sol.y[i0 + 4]
    return out
