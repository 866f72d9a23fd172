"""The stiff-safe integrator: fixed-step BDF2 (backward Euler start), Newton with analytic Jacobian.

Each output sample is split into ``n_sub`` equal sub-steps ``h``. One step solves::

    x_{n+1} - (4/3) x_n + (1/3) x_{n-1} = (2/3) h f(x_{n+1}, t_{n+1})        BDF2
    x_1 - x_0 = h f(x_1, t_1)                                                  BE, first step

The combustion block (two feed lines, chamber) is linear in its states once the mixture ratio is
known, so its implicit step is solved in closed form; it drives the walls one way (the water does
not act on the gas). Each water branch (5 states) is solved by Newton on
``(I - g h J) dx = -(x - hist - g h f)`` with ``J`` from :func:`~workbench.sim.water.branch_rhs`.
BDF2 is A-stable and L-stable enough that hydraulic modes with time constants far below ``h``
are damped, not amplified.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from workbench.sim.combustion import (
    C_STAR_TABLE_M_S,
    MR_TABLE,
    T_AD_TABLE_K,
    chamber_rate_constant,
    interp_clamped,
)
from workbench.sim.sequence import smoothstep, supply_pressure_pa, valve_opening
from workbench.sim.thermal import gas_ha
from workbench.sim.water import HA_REF, N_BRANCH_AUX, N_BRANCH_STATES, N_GAS, Q_NOM, branch_rhs

__all__ = ["run_kernel", "N_TRUTH_PER_BRANCH", "N_COMB_OUT"]

# indices of the global parameter vector
G_SUPPLY, G_DRAIN, G_TIN, G_WATER_RAMP, G_IGN, G_IGN_RAMP, G_SHUT, G_SHUT_RAMP = range(8)
G_AMB, G_PC_REF, G_VC, G_AT, G_WALL_FRAC = range(8, 13)
# per feed line (GOX at 13, GH2 at 18): RT/V, G_reg, k_valve = A Gamma / sqrt(RT), P_set,
# P_set after the throttle step (equal to P_set without one)
G_LINE0 = 13
# realistic profile (all zero, the step at +inf, in the ideal one): supply drift [Pa/s], two
# ripple components (amplitude [Pa], angular frequency [rad/s], phase), inlet temperature drift
# [K/s], throttle step start and ramp [s] (file time)
G_SUPPLY_DRIFT, G_RIP_A1, G_RIP_W1, G_RIP_PH1, G_RIP_A2, G_RIP_W2, G_RIP_PH2 = range(23, 30)
G_TIN_DRIFT, G_STEP, G_STEP_RAMP = range(30, 33)
# a second burn (artefact ``two-burn``): the first burn's shutdown start and the re-ignition
# [s] (file time; the re-ignition at +inf: one burn, and the first shutdown is unused)
G_SHUT1, G_REIGN = 33, 34
G_LEN = 35

N_TRUTH_PER_BRANCH = 6  # P1, P2, Q (inlet), T_in, T_out (= T2), T_wall
N_COMB_OUT = 6  # Pc, MR, GH2.Q, GOX.Q, GH2.P, GOX.P
N_COMB_AUX = 3  # T_ad core, c*, T_gas at the wall

# fault codes of the kernel's fault table rows [code, branch, onset_file_s, transient_s, intensity]
CODE_L1, CODE_L2, CODE_L3 = 1.0, 2.0, 3.0


@njit(cache=True)
def _supply_pa(t_s: float, g) -> float:
    """Supply pressure [Pa] at file time ``t_s``: the regulated set point with its ripple and
    drift, established over the water valve's opening."""
    varied = (
        g[G_SUPPLY]
        + g[G_SUPPLY_DRIFT] * t_s
        + g[G_RIP_A1] * math.sin(g[G_RIP_W1] * t_s + g[G_RIP_PH1])
        + g[G_RIP_A2] * math.sin(g[G_RIP_W2] * t_s + g[G_RIP_PH2])
    )
    return supply_pressure_pa(t_s, varied, g[G_DRAIN], g[G_WATER_RAMP])


@njit(cache=True)
def _water_in_k(t_s: float, g) -> float:
    """Water inlet temperature [K] at file time ``t_s`` (with its drift)."""
    return g[G_TIN] + g[G_TIN_DRIFT] * t_s


@njit(cache=True)
def _opening(t_s: float, g) -> float:
    """Share of the feed valves open at file time ``t_s``: one burn from ignition to the
    shutdown, or two (ignition to ``G_SHUT1``, re-ignition ``G_REIGN`` to the shutdown)."""
    if g[G_REIGN] < math.inf:
        return valve_opening(
            t_s, g[G_IGN], g[G_IGN_RAMP], g[G_SHUT1], g[G_SHUT_RAMP]
        ) + valve_opening(t_s, g[G_REIGN], g[G_IGN_RAMP], g[G_SHUT], g[G_SHUT_RAMP])
    return valve_opening(t_s, g[G_IGN], g[G_IGN_RAMP], g[G_SHUT], g[G_SHUT_RAMP])


@njit(cache=True)
def _ramp(t_s: float, onset_s: float, transient_s: float) -> float:
    if t_s <= onset_s:
        return 0.0
    if transient_s <= 0.0 or t_s >= onset_s + transient_s:
        return 1.0
    return (t_s - onset_s) / transient_s


@njit(cache=True)
def _solve_small(a, b):
    """Solve ``a x = b`` in place (Gaussian elimination, partial pivoting); ``b`` becomes ``x``."""
    n = b.size
    for k in range(n):
        piv = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                piv = i
        if piv != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[piv, j]
                a[piv, j] = tmp
            tmp = b[k]
            b[k] = b[piv]
            b[piv] = tmp
        for i in range(k + 1, n):
            m = a[i, k] / a[k, k]
            if m != 0.0:
                for j in range(k, n):
                    a[i, j] -= m * a[k, j]
                b[i] -= m * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, n):
            s -= a[k, j] * b[j]
        b[k] = s / a[k, k]


@njit(cache=True)
def _fault_shares(t_s, faults, n_branch, leak, out_share):
    """Fault profiles at file time ``t_s``: per-branch leak share and outlet section share,
    and the GH2 valve section share (returned)."""
    fuel_share = 1.0
    for b in range(n_branch):
        leak[b] = 0.0
        out_share[b] = 1.0
    for i in range(faults.shape[0]):
        code = faults[i, 0]
        b = int(faults[i, 1])
        r = _ramp(t_s, faults[i, 2], faults[i, 3]) * faults[i, 4]
        if code == CODE_L1:
            fuel_share *= 1.0 - r
        elif code == CODE_L2:
            out_share[b] *= 1.0 - r
        elif code == CODE_L3:
            leak[b] += r
    return fuel_share


@njit(cache=True)
def _combustion_step(comb, comb_prev, g, h, gam, c_n, c_p, opening, fuel_share, step, new):
    """One implicit step of the feed lines and the chamber, in closed form (in place).

    ``step`` (0..1) is the progress of the throttle step. Returns the valve flows and the
    mixture ratio at the new time (m_ox, m_f, MR)."""
    for j in range(2):
        o = G_LINE0 + 5 * j
        share = opening * (fuel_share if j == 1 else 1.0)
        hst = c_n * comb[j] + c_p * comb_prev[j]
        p_set = g[o + 3] + step * (g[o + 4] - g[o + 3])
        # P' = RT/V (G (P_set - P) - share k_v P), linear in P
        new[j] = (hst + gam * h * g[o] * g[o + 1] * p_set) / (
            1.0 + gam * h * g[o] * (g[o + 1] + share * g[o + 2])
        )
    m_ox = opening * g[G_LINE0 + 2] * new[0]
    m_f = opening * fuel_share * g[G_LINE0 + 5 + 2] * new[1]
    mr = m_ox / m_f if m_f > 1.0e-9 else 0.0
    c_star = interp_clamped(mr, MR_TABLE, C_STAR_TABLE_M_S)
    kc = chamber_rate_constant(mr, g[G_VC])
    hst = c_n * comb[2] + c_p * comb_prev[2]
    # Pc' = K (m_in - A_t (Pc - P_amb) / c*), linear in Pc once MR is known
    new[2] = (hst + gam * h * kc * (m_ox + m_f + g[G_AT] * g[G_AMB] / c_star)) / (
        1.0 + gam * h * kc * g[G_AT] / c_star
    )
    comb_prev[:] = comb
    comb[:] = new
    return m_ox, m_f, mr


@njit(cache=True)
def _branch_step(x, x_prev, b, p, inputs, h, gam, c_n, c_p, first, newton_tol, max_newton, ws):
    """One implicit step of water branch ``b`` by Newton (rows ``x[b]``, ``x_prev[b]`` updated).

    ``inputs`` = [Ps, Pd, T_in, leak share, outlet share, hA_gas, T_gas]; ``ws`` is the
    :func:`_workspace` tuple of scratch arrays. Returns (converged, iterations)."""
    ns = N_BRANCH_STATES
    f, rhs, hist, xn, xi, scale, aux, jac, mat = ws
    scale[0], scale[1], scale[2], scale[3], scale[4] = 1.0e5, p[Q_NOM], 1.0e5, 1.0, 1.0
    for i in range(ns):
        xn[i] = x[b, i]
        hist[i] = c_n * x[b, i] + c_p * x_prev[b, i]
        # predictor: linear extrapolation (BE start: the last state)
        xi[i] = x[b, i] if first else 2.0 * x[b, i] - x_prev[b, i]
    converged = False
    iterations = 0
    for _it in range(max_newton):
        iterations += 1
        branch_rhs(
            xi,
            p,
            inputs[0],
            inputs[1],
            inputs[2],
            inputs[3],
            inputs[4],
            inputs[5],
            inputs[6],
            f,
            jac,
            aux,
        )
        for i in range(ns):
            # G(x) = x - hist - g h f(x);  (I - g h J) dx = -G
            rhs[i] = -(xi[i] - hist[i] - gam * h * f[i])
            for j in range(ns):
                mat[i, j] = -gam * h * jac[i, j]
            mat[i, i] += 1.0
        _solve_small(mat, rhs)
        converged = True
        for i in range(ns):
            xi[i] += rhs[i]
            if abs(rhs[i]) > newton_tol * (abs(xi[i]) + scale[i]):
                converged = False
        if converged:
            break
    for i in range(ns):
        x_prev[b, i] = xn[i]
        x[b, i] = xi[i]
    return converged, iterations


@njit(cache=True)
def _workspace():
    """Scratch arrays of a branch step: f, rhs, hist, x_n, x_i, scale, aux, J, I - g h J."""
    ns = N_BRANCH_STATES
    return (
        np.empty(ns),
        np.empty(ns),
        np.empty(ns),
        np.empty(ns),
        np.empty(ns),
        np.empty(ns),
        np.empty(N_BRANCH_AUX),
        np.empty((ns, ns)),
        np.empty((ns, ns)),
    )


@njit(cache=True)
def _sample(
    k, x, comb, bp, g, t_s, faults, leak, out_share, m_ox, m_f, mr, t_gas, ws, truth, aux_out
):
    """Write the outputs of sample ``k`` from the current states."""
    nb = bp.shape[0]
    f, aux, jac = ws[0], ws[6], ws[7]
    _fault_shares(t_s, faults, nb, leak, out_share)
    ps = _supply_pa(t_s, g)
    t_in = _water_in_k(t_s, g)
    for b in range(nb):
        p = bp[b]
        ha = gas_ha(comb[2], g[G_PC_REF], g[G_AMB], p[HA_REF], p[N_GAS])
        branch_rhs(x[b], p, ps, g[G_DRAIN], t_in, leak[b], out_share[b], ha, t_gas, f, jac, aux)
        r0 = b * N_TRUTH_PER_BRANCH
        truth[r0 + 0, k] = x[b, 0]
        truth[r0 + 1, k] = x[b, 2]
        truth[r0 + 2, k] = aux[0]
        truth[r0 + 3, k] = t_in
        truth[r0 + 4, k] = x[b, 3]
        truth[r0 + 5, k] = x[b, 4]
        a0 = b * N_BRANCH_AUX
        aux_out[a0 + 0, k] = x[b, 1]
        for i in range(1, N_BRANCH_AUX):
            aux_out[a0 + i, k] = aux[i]
    r0 = nb * N_TRUTH_PER_BRANCH
    truth[r0 + 0, k] = comb[2]
    truth[r0 + 1, k] = mr
    truth[r0 + 2, k] = m_f
    truth[r0 + 3, k] = m_ox
    truth[r0 + 4, k] = comb[1]
    truth[r0 + 5, k] = comb[0]
    a0 = nb * N_BRANCH_AUX
    aux_out[a0 + 0, k] = interp_clamped(mr, MR_TABLE, T_AD_TABLE_K)
    aux_out[a0 + 1, k] = interp_clamped(mr, MR_TABLE, C_STAR_TABLE_M_S)
    aux_out[a0 + 2, k] = t_gas


@njit(cache=True)
def run_kernel(bp, g, faults, n_samples, dt_s, n_sub, newton_tol, max_newton, truth, aux_out):
    """Integrate the bench from rest; fill ``truth`` and ``aux_out`` sample by sample.

    ``truth`` rows: per branch [P1, P2, Q, T_in, T_out, T_wall], then [Pc, MR, GH2.Q, GOX.Q,
    GH2.P, GOX.P]. ``aux_out`` rows: per branch [q_orifice, q_leak, q_out, Q_w, Q_g], then
    [T_ad, c*, T_gas_wall]. Returns (Newton solves that hit ``max_newton``, Newton iterations).
    """
    nb = bp.shape[0]
    h = dt_s / n_sub
    # water at rest at the drain pressure and the inlet temperature
    x = np.empty((nb, N_BRANCH_STATES))
    for b in range(nb):
        x[b, 0], x[b, 1], x[b, 2], x[b, 3], x[b, 4] = (
            g[G_DRAIN],
            0.0,
            g[G_DRAIN],
            g[G_TIN],
            g[G_TIN],
        )
    x_prev = x.copy()
    # line pressures at their set pressures (valves closed), chamber at the ambient
    comb = np.array([g[G_LINE0 + 3], g[G_LINE0 + 5 + 3], g[G_AMB]])
    comb_prev = comb.copy()
    new = np.empty(3)
    leak = np.empty(nb)
    out_share = np.empty(nb)
    inputs = np.empty(7)
    ws = _workspace()
    failures = 0
    iterations = 0
    first = True
    m_ox, m_f, mr = 0.0, 0.0, 0.0
    t_gas = g[G_TIN]

    for k in range(n_samples):
        t_s = k * dt_s
        for sub in range(n_sub if k > 0 else 0):
            t_s = ((k - 1) * n_sub + sub + 1) * h
            if first:  # backward Euler
                gam, c_n, c_p = 1.0, 1.0, 0.0
            else:  # BDF2
                gam, c_n, c_p = 2.0 / 3.0, 4.0 / 3.0, -1.0 / 3.0
            fuel_share = _fault_shares(t_s, faults, nb, leak, out_share)
            opening = _opening(t_s, g)
            step = smoothstep((t_s - g[G_STEP]) / g[G_STEP_RAMP])
            m_ox, m_f, mr = _combustion_step(
                comb, comb_prev, g, h, gam, c_n, c_p, opening, fuel_share, step, new
            )
            t_gas = interp_clamped(g[G_WALL_FRAC] * mr, MR_TABLE, T_AD_TABLE_K)
            inputs[0] = _supply_pa(t_s, g)
            inputs[1], inputs[2], inputs[6] = g[G_DRAIN], _water_in_k(t_s, g), t_gas
            for b in range(nb):
                inputs[3], inputs[4] = leak[b], out_share[b]
                inputs[5] = gas_ha(comb[2], g[G_PC_REF], g[G_AMB], bp[b, HA_REF], bp[b, N_GAS])
                ok, its = _branch_step(
                    x, x_prev, b, bp[b], inputs, h, gam, c_n, c_p, first, newton_tol, max_newton, ws
                )
                iterations += its
                if not ok:
                    failures += 1
            first = False
        _sample(
            k,
            x,
            comb,
            bp,
            g,
            t_s,
            faults,
            leak,
            out_share,
            m_ox,
            m_f,
            mr,
            t_gas,
            ws,
            truth,
            aux_out,
        )
    return failures, iterations
