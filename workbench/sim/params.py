"""Frozen, typed parameters of the bench model, sized from the design point of ``docs/model.md``.

All values are SI (Pa, kg/s, K, m, s, W). :func:`default_bench` builds the parameter set used
everywhere; ``docs/model.md`` lists the table. The coefficients of the hydraulic laws (inlet line,
orifice, outlet orifice) are sized so that the design point (60 bar supply,
P1 = 45 bar, P2 = 30 bar, 1 bar drain, nominal branch flows) is the steady state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from workbench.channels import SECTIONS

__all__ = [
    "WaterProps",
    "BranchParams",
    "FeedLineParams",
    "CombustionParams",
    "SequenceParams",
    "SensorParams",
    "BenchParams",
    "design_branch",
    "default_bench",
    "BAR",
]

BAR = 1.0e5  # Pa


@dataclass(frozen=True)
class WaterProps:
    """Liquid water at the inlet temperature (IAPWS-95 at 288 K, 45 bar, rounded)."""

    density_kg_m3: float = 999.1
    cp_j_kg_k: float = 4186.0  # c_v ~ c_p for the liquid


@dataclass(frozen=True)
class BranchParams:
    """One water branch: inlet line, cavity 1, orifice, cavity 2, outlet orifice, wall node.

    Flow laws: inlet line and outlet orifice ``dP = k q|q| + r q`` (turbulent + a small laminar
    term that keeps the law invertible at zero flow); connecting orifice with Blasius friction
    ``dP = |q|^1.75 / c^2`` plus the water column inertance ``I = L/A``.
    """

    section: str
    q_nom_kg_s: float
    volume1_m3: float
    volume2_m3: float
    wave_speed_m_s: float
    k_in: float  # inlet line turbulent coefficient [Pa/(kg/s)^2]
    r_in: float  # inlet line laminar coefficient [Pa/(kg/s)]
    c_orifice: float  # Blasius orifice parameter c [kg^0.875 s^-0.875 Pa^-0.5]
    inertance_orifice_1_m: float  # L/A of the connecting passage [1/m]
    k_out: float  # outlet orifice turbulent coefficient [Pa/(kg/s)^2]
    r_out: float  # outlet orifice laminar coefficient [Pa/(kg/s)]
    p1_nom_pa: float  # design cavity 1 pressure (sizes the L3 leak orifice) [Pa]
    h_water_nom_w_m2_k: float  # water-side film coefficient at q_nom [W/m^2/K]
    wall_dx_m: float  # wall thickness between the wall node and the water [m]
    wall_k_w_m_k: float  # wall conductivity [W/m/K]
    s_exchange_m2: float  # wetted exchange area [m^2]
    wall_heat_capacity_j_k: float  # lumped wall node heat capacity [J/K]
    gas_ha_ref_w_k: float  # gas-side h_g * A at the reference chamber pressure [W/K]
    gas_exponent: float = 0.8  # h_g A proportional to the chamber over-pressure^gas_exponent
    water_exponent: float = 0.8  # h_w proportional to the flow^water_exponent

    @property
    def b_1_m_s(self) -> float:
        """``b = a^2 / V2`` of the KF-P model [1/(m s)] (Pa/s per kg/s)."""
        return self.wave_speed_m_s**2 / self.volume2_m3

    def heat_coefficient_h_1_s(self, water: WaterProps, q_kg_s: float | None = None) -> float:
        """Paper Eq. 8: ``H = h_w/(1 + h_w dx/k) S / (c_v rho V2)`` [1/s] at flow ``q`` [kg/s]."""
        q = self.q_nom_kg_s if q_kg_s is None else q_kg_s
        h_w = self.h_water_nom_w_m2_k * (q / self.q_nom_kg_s) ** self.water_exponent
        ua = h_w / (1.0 + h_w * self.wall_dx_m / self.wall_k_w_m_k) * self.s_exchange_m2
        return ua / (water.cp_j_kg_k * water.density_kg_m3 * self.volume2_m3)


@dataclass(frozen=True)
class FeedLineParams:
    """A gas feed line: dome regulator (conductance G) -> line volume -> choked control valve."""

    name: str  # "GOX" or "GH2"
    gas_constant_j_kg_k: float
    gamma: float
    temperature_k: float
    volume_m3: float
    valve_area_m2: float
    regulator_conductance_s_m: float  # m_reg = G (P_set - P_line) [kg/s/Pa]


@dataclass(frozen=True)
class CombustionParams:
    """Feed lines, chamber and the gas-side heat transfer law."""

    gox: FeedLineParams
    gh2: FeedLineParams
    throat_area_m2: float
    chamber_volume_m3: float
    ambient_pa: float
    pc_ref_pa: float  # reference chamber pressure for h_g = h_ref (Pc/Pc_ref)^0.8
    mr_ref: float
    wall_mixture_fraction: float  # near-wall MR = fraction * core MR (fuel-rich outer layer)


@dataclass(frozen=True)
class SequenceParams:
    """Firing sequence timing [s]: water valve opening, ignition ramp, shutdown ramp."""

    water_ramp_s: float = 0.5
    ignition_ramp_s: float = 1.0
    shutdown_ramp_s: float = 0.3
    shutdown_before_end_s: float = 1.0  # shutdown starts this long before the record's end


@dataclass(frozen=True)
class SensorParams:
    """Sensor noise (1 sigma) and lags."""

    pressure_sigma_pa: float = 0.05 * BAR
    flow_sigma_frac: float = 0.005  # of the channel's nominal flow
    temperature_sigma_k: float = 0.3
    wall_tc_tau_s: float = 0.3  # wall thermocouple first-order lag
    water_probe_tau_s: float = 0.1  # water temperature probes (T_in, T_out)
    mr_min_flow_frac: float = 0.02  # MR reads 0 below this share of the nominal GH2 flow


@dataclass(frozen=True)
class BenchParams:
    """Everything the simulator needs, in one frozen object."""

    branches: tuple[BranchParams, ...]
    combustion: CombustionParams
    water: WaterProps = field(default_factory=WaterProps)
    sequence: SequenceParams = field(default_factory=SequenceParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    supply_pa: float = 60.0 * BAR
    drain_pa: float = 1.0 * BAR
    water_in_k: float = 288.0

    def branch(self, section: str) -> BranchParams:
        for b in self.branches:
            if b.section == section:
                return b
        raise KeyError(section)

    def diagnoser_reference(self, section: str) -> dict[str, float]:
        """True parameters of the diagnosers' models for branch ``section`` (SI units).

        ``c`` of PI (``q^0.875 = c sqrt(P1 - P2)`` in steady state), ``b = a^2/V2`` and
        ``d = b c`` of KF-P, ``H`` of KF-T at the nominal flow (Eq. 8; it scales with the
        flow as ``h_w`` does), and the nominal flow.
        """
        b = self.branch(section)
        return {
            "c": b.c_orifice,
            "b": b.b_1_m_s,
            "d": b.b_1_m_s * b.c_orifice,
            "H": b.heat_coefficient_h_1_s(self.water),
            "q_nom_kg_s": b.q_nom_kg_s,
            "volume2_m3": b.volume2_m3,
            "density_kg_m3": self.water.density_kg_m3,
        }


# --- sizing from the design point ---------------------------------------------------------

#: design heating [K] and wall temperature [K] at the reference operating point, per section
_DESIGN: dict[str, tuple[float, float, float]] = {
    # section: (q_nom [kg/s], water heating [K], wall node temperature [K])
    "M": (1.5, 40.0, 520.0),
    "V1": (1.2, 45.0, 560.0),
    "V2": (1.2, 50.0, 580.0),
    "V3": (1.2, 45.0, 560.0),
    "T": (2.0, 35.0, 600.0),
}


def _split_loss(dp_pa: float, q_kg_s: float, laminar_share: float = 0.005) -> tuple[float, float]:
    """``(k, r)`` with ``dp = k q^2 + r q``, the laminar term carrying ``laminar_share`` of dp."""
    r = laminar_share * dp_pa / q_kg_s
    k = (1.0 - laminar_share) * dp_pa / q_kg_s**2
    return k, r


def design_branch(
    section: str,
    q_nom_kg_s: float,
    heating_k: float,
    wall_k: float,
    gas_drive_k: float,
    *,
    water: WaterProps = WaterProps(),
    supply_pa: float = 60.0 * BAR,
    p1_pa: float = 45.0 * BAR,
    p2_pa: float = 30.0 * BAR,
    drain_pa: float = 1.0 * BAR,
    water_in_k: float = 288.0,
) -> BranchParams:
    """Size one branch so the design point is its steady state (see ``docs/model.md``)."""
    k_in, r_in = _split_loss(supply_pa - p1_pa, q_nom_kg_s)
    k_out, r_out = _split_loss(p2_pa - drain_pa, q_nom_kg_s)
    # steady Blasius orifice: q^0.875 = c sqrt(P1 - P2)  (paper Eq. 2, 5-6)
    c_orifice = q_nom_kg_s**0.875 / (p1_pa - p2_pa) ** 0.5
    heat_w = q_nom_kg_s * water.cp_j_kg_k * heating_k
    t_out_k = water_in_k + heating_k
    ua_w_k = heat_w / (wall_k - t_out_k)  # paper Eq. 7 with the cavity-2 water at T_out
    h_w, dx, k_wall = 40.0e3, 2.0e-3, 350.0  # W/m^2/K, m, W/m/K (copper alloy)
    s_exchange = ua_w_k / (h_w / (1.0 + h_w * dx / k_wall))
    return BranchParams(
        section=section,
        q_nom_kg_s=q_nom_kg_s,
        volume1_m3=0.5e-3,
        volume2_m3=0.3e-3,
        wave_speed_m_s=1000.0,
        k_in=k_in,
        r_in=r_in,
        c_orifice=c_orifice,
        inertance_orifice_1_m=0.15 / 1.5e-4,  # 15 cm passage of 1.5 cm^2
        k_out=k_out,
        r_out=r_out,
        p1_nom_pa=p1_pa,
        h_water_nom_w_m2_k=h_w,
        wall_dx_m=dx,
        wall_k_w_m_k=k_wall,
        s_exchange_m2=s_exchange,
        wall_heat_capacity_j_k=1.2 * 385.0,  # 1.2 kg of copper (wall node of one section)
        gas_ha_ref_w_k=heat_w / (gas_drive_k - wall_k),
    )


def _feed_line(
    name: str, r_gas: float, volume_m3: float, m_kg_s: float, p_line_pa: float, droop: float
) -> FeedLineParams:
    from workbench.sim.combustion import choked_flux_factor

    t_k, gamma = 288.0, 1.4
    area = m_kg_s / (p_line_pa * choked_flux_factor(gamma, r_gas, t_k))
    return FeedLineParams(
        name=name,
        gas_constant_j_kg_k=r_gas,
        gamma=gamma,
        temperature_k=t_k,
        volume_m3=volume_m3,
        valve_area_m2=area,
        regulator_conductance_s_m=m_kg_s / (droop * p_line_pa),
    )


def default_bench() -> BenchParams:
    """The reference MASCOTTE-like bench of ``docs/model.md``."""
    from workbench.sim.combustion import adiabatic_temperature_k, c_star_m_s

    pc_ref, mr_ref, ambient = 30.0 * BAR, 4.5, 1.0 * BAR
    throat = 2.5e-4
    wall_frac = 0.45
    m_tot = throat * (pc_ref - ambient) / c_star_m_s(mr_ref)
    m_ox, m_f = m_tot * mr_ref / (1 + mr_ref), m_tot / (1 + mr_ref)
    p_line = 80.0 * BAR  # valves stay choked: P_line / Pc > 1.9 over the operating range
    combustion = CombustionParams(
        gox=_feed_line("GOX", 259.8, 5.0e-3, m_ox, p_line, 0.03),
        gh2=_feed_line("GH2", 4124.2, 10.0e-3, m_f, p_line, 0.03),
        throat_area_m2=throat,
        chamber_volume_m3=1.0e-3,
        ambient_pa=ambient,
        pc_ref_pa=pc_ref,
        mr_ref=mr_ref,
        wall_mixture_fraction=wall_frac,
    )
    gas_drive = adiabatic_temperature_k(wall_frac * mr_ref)
    branches = tuple(design_branch(s, *_DESIGN[s], gas_drive) for s in SECTIONS)
    return BenchParams(branches=branches, combustion=combustion)
