"""Simulation profiles: the ideal bench, and a realistic one that varies from test to test.

``ideal`` is the model of ``docs/model.md`` exactly: the a-priori parameters, a constant 60 bar
supply, the nominal sensor noise and lags, every channel at the record's rate. Its outputs never
change.

``realistic`` draws, per test from the test's seed, what differs between two firings on a real
bench (:class:`Variation`, ranges in :class:`RealisticRanges`):

* hydraulics: orifice coefficients (connecting orifice ``c``, inlet line ``k_in``, outlet orifice
  ``k_out``) ``x (1 + u)``, ``u`` uniform in ``+-orifice_spread`` per test and branch; wall
  conductance (wetted exchange area) ``+-wall_spread``; cavity-2 volume ``+-volume_spread``; the
  water density of the drawn inlet temperature (so the water mass ``rho V2`` is not the a-priori
  one);
* supply: set point uniform in ``supply_bar``, ripple ``sum A_i sin(2 pi f_i t + phi_i)``
  (random phases), a linear drift over the test uniform in ``supply_drift_bar``;
* water inlet temperature uniform in ``water_in_k`` with a linear drift in ``water_in_drift_k``;
* sensors: a constant offset per test and channel (pressure ``N(0, pressure_offset_pa)``, flow
  ``N(0, flow_offset_frac q_nom)``, temperature ``+-U(temperature_offset_k)``), noise sigma
  scaled ``x U(noise_scale)`` per channel, lags of the temperature channels ``U(lag_s)`` per
  channel.

``realistic-held`` is ``realistic`` with a multi-rate acquisition exported on one time base: the
channels of :attr:`RealisticRanges.slow_rates_hz` (temperatures and flows, 100 Hz) are sampled at
their own rate and held between samples (zero-order hold), as a single-time-base export of a
multi-rate acquisition writes them. Written to TDMS, those channels go to groups of their own
rate (natively multi-rate, :mod:`workbench.sim.multirate`).

``bench-like`` is ``realistic`` (the same draws, so test ``k`` varies as the realistic test
``k``) with a model *structure* that differs from the diagnosers' own
(:class:`BenchStructure`, ranges in :class:`BenchLikeRanges`, drawn from ``[seed, 5]``):

* heat transfer: the gas-side law ``h_g A ~ (Pc - P_amb)^n_g`` with ``n_g`` in 0.7-0.9 and the
  water-side film coefficient ``h_w ~ q^n_w`` with ``n_w`` in 0.6-0.95, per branch (the model's
  exponents are 0.8 and 0.8);
* temperature sensors of second order: a second first-order lag after the first, of its own
  time constant per channel (so ``T_in``, ``T_out`` and ``T_wall`` of one energy balance lag
  differently), and a transport delay of the outlet probe (``T_out``, 0-100 ms);
* a slow thermal drift of the wall thermocouple: the structure around it warms over the
  firing, ``T_wall`` reads ``+ A (1 - exp(-t / tau))`` after ignition (``A`` 1-6 K, ``tau``
  30-120 s);
* per-channel gain errors of +-0.5 % (pressures and flows on their value, temperatures on
  their Celsius value);
* coloured sensor noise: each channel's noise (same 1 sigma) is a share ``w`` (0.3-0.8) of an
  AR(1) process of correlation time 0.02-1 s (log-uniform), the rest white.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from workbench.channels import ALL_CHANNELS, SECTIONS
from workbench.errors import WorkbenchError
from workbench.record import OperatingPoint
from workbench.sim.params import BAR, BenchParams, WaterProps

__all__ = [
    "PROFILES",
    "IDEAL",
    "REALISTIC",
    "REALISTIC_HELD",
    "BENCH_LIKE",
    "RealisticRanges",
    "BenchLikeRanges",
    "BenchStructure",
    "Variation",
    "ThrottleStep",
    "check_profile",
    "draw_variation",
    "varied_bench",
    "draw_operating_point",
    "water_density_kg_m3",
    "hold_slow_channels",
]

IDEAL = "ideal"
REALISTIC = "realistic"
REALISTIC_HELD = "realistic-held"
BENCH_LIKE = "bench-like"
#: Known profiles, in display order.
PROFILES: tuple[str, ...] = (IDEAL, REALISTIC, REALISTIC_HELD, BENCH_LIKE)


@dataclass(frozen=True)
class ThrottleStep:
    """A nominal throttle step within a firing: from ``at_s`` (test time) the operating point
    ramps (smoothstep over ``ramp_s``) to ``to``."""

    at_s: float
    to: OperatingPoint
    ramp_s: float = 1.0


@dataclass(frozen=True)
class RealisticRanges:
    """Ranges of the per-test variation of the realistic profile (SI unless named)."""

    orifice_spread: float = 0.03
    wall_spread: float = 0.05
    volume_spread: float = 0.10
    supply_bar: tuple[float, float] = (59.0, 61.0)
    supply_drift_bar: tuple[float, float] = (-1.5, -0.5)
    ripple: tuple[tuple[float, float], ...] = ((0.15 * BAR, 2.3), (0.05 * BAR, 37.0))
    water_in_k: tuple[float, float] = (283.0, 292.0)
    water_in_drift_k: tuple[float, float] = (-1.0, 1.0)
    pressure_offset_pa: float = 0.02 * BAR
    flow_offset_frac: float = 0.002
    temperature_offset_k: tuple[float, float] = (0.2, 0.3)
    noise_scale: tuple[float, float] = (0.8, 1.25)
    lag_s: tuple[float, float] = (0.1, 0.5)
    #: signal -> acquisition rate [Hz] of the slow channels (realistic-held)
    slow_rates_hz: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType(
            {"T_in": 100.0, "T_out": 100.0, "T_wall": 100.0, "Q": 100.0}
        )  # fmt: skip
    )
    pc_bar: tuple[float, float] = (25.0, 36.0)
    mr: tuple[float, float] = (4.0, 4.8)


@dataclass(frozen=True)
class BenchLikeRanges:
    """Ranges of the structural differences of the bench-like profile (module docstring)."""

    gas_exponent: tuple[float, float] = (0.7, 0.9)
    water_exponent: tuple[float, float] = (0.6, 0.95)
    lag2_s: tuple[float, float] = (0.02, 0.3)  # second lag of the temperature sensors [s]
    t_out_delay_s: tuple[float, float] = (0.0, 0.1)  # transport delay of T_out [s]
    wall_drift_k: tuple[float, float] = (1.0, 6.0)
    wall_drift_tau_s: tuple[float, float] = (30.0, 120.0)
    gain: float = 0.005  # gain error, uniform +-
    coloured_share: tuple[float, float] = (0.3, 0.8)  # share of the noise variance
    coloured_tau_s: tuple[float, float] = (0.02, 1.0)  # log-uniform


@dataclass(frozen=True)
class BenchStructure:
    """What one bench-like test draws beyond the realistic variation: per branch the heat
    transfer exponents and the wall thermocouple's drift ``(A [K], tau [s])``; per channel the
    second lag and delay [s] (temperatures), the gain (``1 + error``) and the coloured noise
    ``(share of the variance, correlation time [s])``."""

    gas_exponent: Mapping[str, float]
    water_exponent: Mapping[str, float]
    wall_drift: Mapping[str, tuple[float, float]]
    lag2_s: Mapping[str, float]
    delay_s: Mapping[str, float]
    gain: Mapping[str, float]
    coloured: Mapping[str, tuple[float, float]]


def _draw_structure(seed: int, r: BenchLikeRanges) -> BenchStructure:
    rng = np.random.default_rng([seed, 5])
    gas = {s: float(rng.uniform(*r.gas_exponent)) for s in SECTIONS}
    water = {s: float(rng.uniform(*r.water_exponent)) for s in SECTIONS}
    drift = {s: (float(rng.uniform(*r.wall_drift_k)), float(rng.uniform(*r.wall_drift_tau_s)))
             for s in SECTIONS}  # fmt: skip
    lag2: dict[str, float] = {}
    delay: dict[str, float] = {}
    gain: dict[str, float] = {}
    coloured: dict[str, tuple[float, float]] = {}
    log_tau = np.log(r.coloured_tau_s)
    for name in ALL_CHANNELS:
        signal = name.split(".", 1)[1]
        if signal.startswith("T"):
            lag2[name] = float(rng.uniform(*r.lag2_s))
            if signal == "T_out":
                delay[name] = float(rng.uniform(*r.t_out_delay_s))
        gain[name] = 1.0 + float(rng.uniform(-r.gain, r.gain))
        coloured[name] = (float(rng.uniform(*r.coloured_share)),
                          float(np.exp(rng.uniform(*log_tau))))  # fmt: skip
    return BenchStructure(gas, water, drift, lag2, delay, gain, coloured)


@dataclass(frozen=True)
class Variation:
    """What one realistic test draws (see the module docstring). Per-branch and per-channel
    values are mappings by section or channel name."""

    orifice_scale: Mapping[str, float]
    k_in_scale: Mapping[str, float]
    k_out_scale: Mapping[str, float]
    wall_scale: Mapping[str, float]
    volume2_scale: Mapping[str, float]
    supply_pa: float
    supply_drift_pa: float  # over the whole record (water on to the end) [Pa]
    ripple: tuple[tuple[float, float, float], ...]  # (amplitude [Pa], frequency [Hz], phase)
    water_in_k: float
    water_in_drift_k: float  # over the whole record [K]
    offsets: Mapping[str, float]
    noise_scale: Mapping[str, float]
    lag_s: Mapping[str, float]
    slow_rates_hz: Mapping[str, float]  # channel -> rate [Hz]; empty unless held
    structure: BenchStructure | None = None  # bench-like only

    def summary(self) -> dict[str, float]:
        """A few scalar figures for the test's metadata (``extra``)."""
        return {
            "supply_bar": round(self.supply_pa / BAR, 4),
            "supply_drift_bar": round(self.supply_drift_pa / BAR, 4),
            "water_in_k": round(self.water_in_k, 3),
            "water_in_drift_k": round(self.water_in_drift_k, 3),
        }


def check_profile(name: str) -> str:
    """``name`` if it is a known profile, else a :class:`WorkbenchError` listing them."""
    if name not in PROFILES:
        raise WorkbenchError(None, f"unknown profile {name!r} (known: {', '.join(PROFILES)})")
    return name


def water_density_kg_m3(t_k: float) -> float:
    """Liquid water density near 45 bar [kg/m^3], quadratic fit 280-300 K (IAPWS-95, +-0.1)."""
    dt = t_k - 277.13
    return 1002.1 - 0.0075 * dt * dt


def draw_operating_point(seed: int, ranges: RealisticRanges | None = None) -> OperatingPoint:
    """An operating point drawn uniformly in the realistic ranges (Pc 25-36 bar, MR 4.0-4.8)."""
    r = ranges or RealisticRanges()
    rng = np.random.default_rng([seed, 3])
    return OperatingPoint(
        round(float(rng.uniform(*r.pc_bar)), 2), round(float(rng.uniform(*r.mr)), 3)
    )


def _uniform_spread(rng: np.random.Generator, spread: float) -> dict[str, float]:
    return {s: 1.0 + float(rng.uniform(-spread, spread)) for s in SECTIONS}


def draw_variation(
    profile: str,
    seed: int,
    bench: BenchParams,
    ranges: RealisticRanges | None = None,
    structure: BenchLikeRanges | None = None,
) -> Variation | None:
    """The test's variation (None for the ideal profile), reproducible from ``seed``;
    ``structure``: the bench-like profile's ranges (None: defaults)."""
    check_profile(profile)
    if profile == IDEAL:
        return None
    r = ranges or RealisticRanges()
    rng = np.random.default_rng([seed, 2])  # the noise uses seed, the sensor faults [seed, 1]
    orifice = _uniform_spread(rng, r.orifice_spread)
    k_in = _uniform_spread(rng, r.orifice_spread)
    k_out = _uniform_spread(rng, r.orifice_spread)
    wall = _uniform_spread(rng, r.wall_spread)
    volume = _uniform_spread(rng, r.volume_spread)
    supply = float(rng.uniform(*r.supply_bar)) * BAR
    drift = float(rng.uniform(*r.supply_drift_bar)) * BAR
    ripple = tuple((a, f, float(rng.uniform(0.0, 2.0 * math.pi))) for a, f in r.ripple)
    t_in = float(rng.uniform(*r.water_in_k))
    t_drift = float(rng.uniform(*r.water_in_drift_k))
    offsets: dict[str, float] = {}
    noise: dict[str, float] = {}
    lags: dict[str, float] = {}
    for name in ALL_CHANNELS:
        section, signal = name.split(".", 1)
        noise[name] = float(rng.uniform(*r.noise_scale))
        if signal in ("P1", "P2", "P", "Pc"):
            offsets[name] = float(rng.normal(0.0, r.pressure_offset_pa))
        elif signal == "Q" and section in SECTIONS:
            q_nom = bench.branch(section).q_nom_kg_s
            offsets[name] = float(rng.normal(0.0, r.flow_offset_frac * q_nom))
        elif signal.startswith("T"):
            sign = 1.0 if rng.random() < 0.5 else -1.0
            offsets[name] = sign * float(rng.uniform(*r.temperature_offset_k))
            lags[name] = float(rng.uniform(*r.lag_s))
    slow: dict[str, float] = {}
    if profile == REALISTIC_HELD:
        for name in ALL_CHANNELS:
            section, signal = name.split(".", 1)
            if section in SECTIONS and signal in r.slow_rates_hz:
                slow[name] = float(r.slow_rates_hz[signal])
    return Variation(
        orifice_scale=orifice,
        k_in_scale=k_in,
        k_out_scale=k_out,
        wall_scale=wall,
        volume2_scale=volume,
        supply_pa=supply,
        supply_drift_pa=drift,
        ripple=ripple,
        water_in_k=t_in,
        water_in_drift_k=t_drift,
        offsets=offsets,
        noise_scale=noise,
        lag_s=lags,
        slow_rates_hz=slow,
        structure=(
            _draw_structure(seed, structure or BenchLikeRanges()) if profile == BENCH_LIKE else None
        ),
    )


def varied_bench(bench: BenchParams, v: Variation) -> BenchParams:
    """The bench's true parameters for one realistic test (the a-priori ones stay in ``bench``).

    The Blasius coefficient scales as ``c`` (``q^0.875 = c sqrt(dP)``), the turbulent line
    coefficients as ``k`` (``dP = k q^2``): a ``+3 %`` orifice coefficient passes 3 % more
    (``c``) or loses 3 % more (``k``).
    """
    st = v.structure
    branches = tuple(
        replace(
            b,
            gas_exponent=b.gas_exponent if st is None else st.gas_exponent[b.section],
            water_exponent=b.water_exponent if st is None else st.water_exponent[b.section],
            c_orifice=b.c_orifice * v.orifice_scale[b.section],
            k_in=b.k_in * v.k_in_scale[b.section],
            k_out=b.k_out * v.k_out_scale[b.section],
            s_exchange_m2=b.s_exchange_m2 * v.wall_scale[b.section],
            volume2_m3=b.volume2_m3 * v.volume2_scale[b.section],
        )
        for b in bench.branches
    )
    water = WaterProps(water_density_kg_m3(v.water_in_k), bench.water.cp_j_kg_k)
    return replace(
        bench, branches=branches, water=water, supply_pa=v.supply_pa, water_in_k=v.water_in_k
    )


def hold_slow_channels(
    data: np.ndarray, channels: tuple[str, ...], rate_hz: float, slow_rates_hz: Mapping[str, float]
) -> np.ndarray:
    """Rows of the slow channels sampled every ``rate_hz / slow`` samples and held between
    (a copy). The ratio must be a whole number of samples."""
    out = np.array(data, dtype=np.float64)
    idx = np.arange(out.shape[1])
    for i, name in enumerate(channels):
        slow = slow_rates_hz.get(name)
        if slow is None:
            continue
        ratio = rate_hz / slow
        m = int(round(ratio))
        if m < 1 or abs(ratio - m) > 1e-9:
            raise WorkbenchError(
                None,
                f"{name}: acquisition rate {slow:g} Hz does not divide the record rate "
                f"{rate_hz:g} Hz (held samples need a whole ratio)",
            )
        out[i] = out[i][idx - idx % m]
    return out
