"""Steady state near the design table (docs/model.md), balances, the record's shape and
metadata."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.channels import ALL_CHANNELS, SECTIONS
from workbench.record import OperatingPoint
from workbench.sim import SimSpec, default_bench, simulate
from workbench.sim.analysis import window_mean

DURATION_S = 14.0


def steady(record, channel: str, t0: float = 11.0, t1: float = 13.0) -> float:
    return window_mean(record, channel, t0, t1)


Q_NOM = {"M": 1.5, "V1": 1.2, "V2": 1.2, "V3": 1.2, "T": 2.0}


def test_record_shape_and_time_base(nominal):
    rec = nominal.record
    assert rec.channels == ALL_CHANNELS
    assert rec.n_samples == int((2.0 + DURATION_S) * 1000) + 1
    assert rec.t[0] == pytest.approx(-2.0)
    assert rec.t[-1] == pytest.approx(DURATION_S)
    assert rec.sample_rate_hz == pytest.approx(1000.0)
    assert nominal.truth.channels == rec.channels
    assert np.array_equal(nominal.truth.t, rec.t)
    assert rec.meta.nominal is True and rec.meta.faults == ()
    assert nominal.newton_failures == 0


@pytest.mark.parametrize("section", SECTIONS)
def test_branch_steady_state_matches_spec_table(nominal, section):
    rec = nominal.record
    assert steady(rec, f"{section}.P1") == pytest.approx(45e5, abs=0.05e5)
    assert steady(rec, f"{section}.P2") == pytest.approx(30e5, abs=0.05e5)
    assert steady(rec, f"{section}.Q") == pytest.approx(Q_NOM[section], rel=0.005)
    assert steady(rec, f"{section}.T_in") == pytest.approx(288.0, abs=0.2)
    heating = steady(rec, f"{section}.T_out") - steady(rec, f"{section}.T_in")
    assert 30.0 <= heating <= 70.0
    assert steady(rec, f"{section}.T_wall") > steady(rec, f"{section}.T_out") + 100.0


def test_combustion_reaches_operating_point(nominal):
    rec = nominal.record
    assert steady(rec, "chamber.Pc") == pytest.approx(30e5, rel=0.002)
    assert steady(rec, "chamber.MR") == pytest.approx(4.5, rel=0.01)
    # choked valves: line pressure well above 1.9 x Pc
    assert steady(rec, "GH2.P") > 1.9 * steady(rec, "chamber.Pc")
    assert steady(rec, "GOX.P") > 1.9 * steady(rec, "chamber.Pc")


def test_noise_levels_are_the_spec_sigmas(nominal):
    rec, tru = nominal.record, nominal.truth
    window = (rec.t > 9.0) & (rec.t < 13.0)
    for name, sigma in [("V2.P2", 0.05e5), ("V2.Q", 0.005 * 1.2), ("chamber.Pc", 0.05e5)]:
        resid = rec[name][window] - tru[name][window]
        assert np.std(resid) == pytest.approx(sigma, rel=0.05)
        assert abs(np.mean(resid)) < 4 * sigma / np.sqrt(resid.size)


def test_mass_balance_supply_equals_branches_plus_leak(l3_max):
    internal, truth = l3_max.internal, l3_max.truth
    steady_mask = (truth.t > 11.0) & (truth.t < 13.0)
    supply = internal["supply.Q"][steady_mask]
    drained = sum(internal[f"{s}.q_out"][steady_mask] for s in SECTIONS)
    leaked = sum(internal[f"{s}.q_leak"][steady_mask] for s in SECTIONS)
    assert leaked.mean() == pytest.approx(0.5 * 1.2 * np.sqrt((34.6 - 1) / 44.0), rel=0.05)
    np.testing.assert_allclose(supply, drained + leaked, rtol=1e-6)


@pytest.mark.parametrize("section", SECTIONS)
def test_energy_balance_per_branch(nominal, section):
    internal, truth = nominal.internal, nominal.truth
    cp = default_bench().water.cp_j_kg_k
    heat_w = steady(internal, f"{section}.heat_water_W")
    heat_g = steady(internal, f"{section}.heat_gas_W")
    q = steady(internal, f"{section}.q_orifice")
    rise = steady(truth, f"{section}.T_out") - steady(truth, f"{section}.T_in")
    assert heat_w == pytest.approx(heat_g, rel=1e-3)  # wall node in equilibrium
    assert q * cp * rise == pytest.approx(heat_w, rel=1e-3)  # water carries the heat away


def test_operating_point_changes_the_steady_state():
    hot = simulate(SimSpec(duration_s=8.0, noise=False, operating_point=OperatingPoint(35.0, 5.5)))
    assert steady(hot.truth, "chamber.Pc", 5.0, 6.0) == pytest.approx(35e5, rel=0.002)
    assert steady(hot.truth, "chamber.MR", 5.0, 6.0) == pytest.approx(5.5, rel=0.002)


@pytest.mark.parametrize("section", SECTIONS)
def test_steady_state_satisfies_the_diagnoser_models(nominal, section):
    """PI and KF-T model relations hold on the truth with the documented true parameters."""
    ref = default_bench().diagnoser_reference(section)
    tru, internal = nominal.truth, nominal.internal
    q = steady(tru, f"{section}.Q")
    dp = steady(tru, f"{section}.P1") - steady(tru, f"{section}.P2")
    assert q == pytest.approx(ref["c"] * q**0.125 * dp**0.5, rel=1e-6)  # PI: y = h c
    # KF-P: 0 = -b q + d q^0.125 sqrt(P1 - P2)
    assert -ref["b"] * q + ref["d"] * q**0.125 * dp**0.5 == pytest.approx(0.0, abs=1e-3 * ref["b"])
    # KF-T: 0 = q (T_in - T2)/(rho V2) + H (T_wall - T2)
    t_in, t2 = steady(tru, f"{section}.T_in"), steady(tru, f"{section}.T_out")
    t_wall = steady(tru, f"{section}.T_wall")
    rho_v2 = ref["density_kg_m3"] * ref["volume2_m3"]
    flow_term = q * (t_in - t2) / rho_v2
    assert flow_term + ref["H"] * (t_wall - t2) == pytest.approx(0.0, abs=1e-3 * abs(flow_term))
    assert steady(internal, f"{section}.q_orifice") == pytest.approx(q, rel=1e-9)


def _integral(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def test_energy_is_conserved_through_a_transient(l2_max):
    """Over a window holding the L2 transient: gas heat in = wall storage + heat to water, and
    heat to water = water storage + heat carried away (trapezoid on the 1 kHz samples)."""
    bench = default_bench()
    cp, rho_v2 = bench.water.cp_j_kg_k, bench.water.density_kg_m3 * 0.3e-3
    c_wall = bench.branch("V2").wall_heat_capacity_j_k
    rec, internal = l2_max.truth, l2_max.internal
    win = (rec.t >= 7.0) & (rec.t <= 12.0)
    t = rec.t[win]
    t_wall, t2 = rec["V2.T_wall"][win], rec["V2.T_out"][win]
    q_gas = _integral(internal["V2.heat_gas_W"][win], t)
    q_water = _integral(internal["V2.heat_water_W"][win], t)
    wall_store = c_wall * (t_wall[-1] - t_wall[0])
    assert abs(wall_store) > 0.02 * q_water  # the window really holds a transient
    assert q_gas == pytest.approx(wall_store + q_water, rel=1e-3)
    carried = _integral(internal["V2.q_orifice"][win] * cp * (t2 - rec["V2.T_in"][win]), t)
    water_store = rho_v2 * cp * (t2[-1] - t2[0])
    assert q_water == pytest.approx(water_store + carried, rel=1e-3)
