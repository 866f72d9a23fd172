"""The top-level simulator: :class:`SimSpec` in, :class:`SimResult` (sensor record + truth) out.

Time bases: the record starts at file time 0 (water on) and ends at ``ignition_s + duration_s``;
``duration_s`` is the test time after ignition. Samples are at ``k / rate_hz`` in file time, so
test time ``t = k / rate_hz - ignition_s`` (negative before ignition).
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from workbench.channels import ALL_CHANNELS, BRANCH_SIGNALS, SECTIONS, branch_channel
from workbench.errors import WorkbenchError
from workbench.record import Fault, OperatingPoint, TestMeta, TestRecord
from workbench.sim.artefacts import (
    ArtefactInputs,
    apply_record_artefacts,
    artefact_inputs,
    check_artefacts,
)
from workbench.sim.combustion import choked_flux_factor, regulator_setpoints_pa
from workbench.sim.failures import check_faults, fault_table
from workbench.sim.integrate import (
    G_AMB,
    G_AT,
    G_DRAIN,
    G_IGN,
    G_IGN_RAMP,
    G_LEN,
    G_LINE0,
    G_PC_REF,
    G_REIGN,
    G_RIP_A1,
    G_SHUT,
    G_SHUT1,
    G_SHUT_RAMP,
    G_STEP,
    G_STEP_RAMP,
    G_SUPPLY,
    G_SUPPLY_DRIFT,
    G_TIN,
    G_TIN_DRIFT,
    G_VC,
    G_WALL_FRAC,
    G_WATER_RAMP,
    _supply_pa,
    run_kernel,
)
from workbench.sim.params import BenchParams, WaterProps, default_bench
from workbench.sim.profile import (
    IDEAL,
    BenchLikeRanges,
    RealisticRanges,
    ThrottleStep,
    Variation,
    check_profile,
    draw_variation,
    hold_slow_channels,
    varied_bench,
    water_density_kg_m3,
)
from workbench.sim.sensors import (
    apply_sensor_fault,
    delayed,
    first_order_lag,
    lag_tau_s,
    noise_sigma,
)
from workbench.sim.water import N_BRANCH_AUX, pack_branch

__all__ = [
    "SimSpec",
    "SimResult",
    "simulate",
    "INTERNAL_SIGNALS",
    "truth_channels",
    "reuse_truth",
    "clear_truth_cache",
    "supply_pressure_pa",
]

#: internal (unmeasured) signals of :attr:`SimResult.internal`, per branch
INTERNAL_SIGNALS: tuple[str, ...] = ("q_orifice", "q_leak", "q_out", "heat_water_W", "heat_gas_W")
_COMBUSTION_INTERNAL = ("chamber.T_ad", "chamber.c_star", "chamber.T_gas_wall")
_TRUTH_COMBUSTION = ("chamber.Pc", "chamber.MR", "GH2.Q", "GOX.Q", "GH2.P", "GOX.P")


def truth_channels() -> tuple[str, ...]:
    """Channel order of the kernel's truth rows (the record uses :data:`ALL_CHANNELS`)."""
    return (
        tuple(branch_channel(s, sig) for s in SECTIONS for sig in BRANCH_SIGNALS)
        + _TRUTH_COMBUSTION
    )


@dataclass(frozen=True)
class SimSpec:
    """One simulated test. Fault onsets in test time (s after ignition).

    ``duration_s`` is the test time after ignition; the record covers file time
    ``[0, ignition_s + duration_s]``. ``max_step_s`` bounds the integrator sub-step
    (each sample is split into ``ceil(1 / (rate_hz max_step_s))`` sub-steps). ``profile`` is
    one of :data:`workbench.sim.profile.PROFILES` (``ideal``: the a-priori bench; the others
    draw a test-to-test variation from ``seed``); ``throttle`` moves the operating point
    within the firing. ``artefacts`` names acquisition artefacts and operating conditions of
    :mod:`workbench.sim.artefacts` (``long`` and ``two-burn`` lengthen the record; the record
    of ``lost-block`` or ``jitter`` has its own time base, the truth keeps the regular one).
    """

    test_id: str = "T01"
    duration_s: float = 30.0
    rate_hz: float = 1000.0
    seed: int = 0
    operating_point: OperatingPoint = field(default_factory=lambda: OperatingPoint(30.0, 4.5))
    faults: tuple[Fault, ...] = ()
    ignition_s: float = 2.0
    campaign: str = "sim"
    description: str = ""
    max_step_s: float = 5.0e-4
    newton_tol: float = 1.0e-10
    noise: bool = True
    profile: str = IDEAL
    throttle: ThrottleStep | None = None
    ranges: RealisticRanges | None = None  # the realistic profile's ranges (None: defaults)
    artefacts: tuple[str, ...] = ()
    structure: BenchLikeRanges | None = None  # the bench-like profile's ranges (None: defaults)

    @property
    def n_samples(self) -> int:
        return int(math.floor((self.ignition_s + self.duration_s) * self.rate_hz + 1e-9)) + 1

    @property
    def substeps(self) -> int:
        return max(1, math.ceil(1.0 / (self.rate_hz * self.max_step_s) - 1e-9))


@dataclass(frozen=True)
class SimResult:
    """A simulated test: the sensor record, the noise-free truth, internal signals.

    ``record``: sensor outputs (lag, noise, sensor faults), ground truth in ``record.meta``.
    ``truth``: the physical values of the same channels on the same time base (no lag, no
    noise, no sensor fault; ``T_wall`` is the wall node). ``internal``: unmeasured signals
    (per branch ``<section>.q_orifice`` ... and ``supply.Q``), for balances and plots.
    """

    spec: SimSpec
    record: TestRecord
    truth: TestRecord
    internal: TestRecord
    params: BenchParams
    newton_failures: int
    newton_iterations: int = 0


def _check_spec(spec: SimSpec) -> None:
    where = f"simulation {spec.test_id!r}"
    if not (spec.rate_hz > 0 and math.isfinite(spec.rate_hz)):
        raise WorkbenchError(None, f"{where}: sample rate {spec.rate_hz} Hz must be positive")
    if not spec.duration_s > 0:
        raise WorkbenchError(None, f"{where}: duration {spec.duration_s} s must be positive")
    if spec.ignition_s < 0.5:
        raise WorkbenchError(
            None,
            f"{where}: ignition at {spec.ignition_s} s leaves no time "
            "for the water flow to establish (>= 0.5 s)",
        )
    op = spec.operating_point
    if not (5.0 <= op.pc_bar <= 50.0 and 1.0 <= op.mr <= 8.0):
        raise WorkbenchError(
            None,
            f"{where}: operating point Pc {op.pc_bar} bar, MR {op.mr} "
            "outside the bench envelope (5-50 bar, MR 1-8)",
        )
    check_faults(spec.faults, where=where, duration_s=spec.duration_s)
    check_profile(spec.profile)
    check_artefacts(spec.artefacts)
    step = spec.throttle
    if step is not None:
        to = step.to
        if not (5.0 <= to.pc_bar <= 50.0 and 1.0 <= to.mr <= 8.0):
            raise WorkbenchError(
                None,
                f"{where}: throttle step to Pc {to.pc_bar} bar, MR {to.mr} "
                "outside the bench envelope (5-50 bar, MR 1-8)",
            )
        if not (0.0 <= step.at_s < spec.duration_s and step.ramp_s > 0.0):
            raise WorkbenchError(
                None,
                f"{where}: throttle step at {step.at_s} s (ramp {step.ramp_s} s) must start "
                f"within the test (0 to {spec.duration_s} s) with a positive ramp",
            )


def _globals(
    spec: SimSpec,
    bench: BenchParams,
    var: Variation | None = None,
    inputs: ArtefactInputs | None = None,
) -> np.ndarray:
    g = np.zeros(G_LEN)
    seq, comb = bench.sequence, bench.combustion
    g[G_SUPPLY], g[G_DRAIN], g[G_TIN] = bench.supply_pa, bench.drain_pa, bench.water_in_k
    g[G_WATER_RAMP] = seq.water_ramp_s
    g[G_IGN], g[G_IGN_RAMP] = spec.ignition_s, seq.ignition_ramp_s
    end_s = (spec.n_samples - 1) / spec.rate_hz
    g[G_SHUT] = max(spec.ignition_s + seq.ignition_ramp_s, end_s - seq.shutdown_before_end_s)
    g[G_SHUT_RAMP] = seq.shutdown_ramp_s
    g[G_SHUT1], g[G_REIGN] = math.inf, math.inf
    g[G_AMB], g[G_PC_REF] = comb.ambient_pa, comb.pc_ref_pa
    g[G_VC], g[G_AT], g[G_WALL_FRAC] = (
        comb.chamber_volume_m3,
        comb.throat_area_m2,
        comb.wall_mixture_fraction,
    )
    setpoints = regulator_setpoints_pa(spec.operating_point, comb)
    stepped = setpoints
    g[G_STEP], g[G_STEP_RAMP] = math.inf, 1.0
    if spec.throttle is not None:
        stepped = regulator_setpoints_pa(spec.throttle.to, comb)
        g[G_STEP] = spec.throttle.at_s + spec.ignition_s
        g[G_STEP_RAMP] = spec.throttle.ramp_s
    if var is not None:
        g[G_SUPPLY_DRIFT] = var.supply_drift_pa / end_s
        for i, (amp_pa, f_hz, phase) in enumerate(var.ripple[:2]):
            g[G_RIP_A1 + 3 * i : G_RIP_A1 + 3 * i + 3] = (amp_pa, 2.0 * math.pi * f_hz, phase)
        g[G_TIN_DRIFT] = var.water_in_drift_k / end_s
    if inputs is not None:
        if inputs.burns_s:
            g[G_SHUT1] = spec.ignition_s + inputs.burns_s[0][1]
            g[G_REIGN] = spec.ignition_s + inputs.burns_s[1][0]
        if inputs.blowdown_pa:
            g[G_SUPPLY_DRIFT] -= inputs.blowdown_pa / (g[G_SHUT] - spec.ignition_s)
    for j, (line, p_set) in enumerate(zip((comb.gox, comb.gh2), setpoints, strict=True)):
        o = G_LINE0 + 5 * j
        g[o + 4] = stepped[j]
        rt = line.gas_constant_j_kg_k * line.temperature_k
        g[o] = rt / line.volume_m3
        g[o + 1] = line.regulator_conductance_s_m
        g[o + 2] = line.valve_area_m2 * choked_flux_factor(
            line.gamma, line.gas_constant_j_kg_k, line.temperature_k
        )
        g[o + 3] = p_set
    return g


def _feed_nominal(spec: SimSpec, bench: BenchParams) -> dict[str, float]:
    from workbench.sim.combustion import c_star_m_s

    comb, op = bench.combustion, spec.operating_point
    m_tot = comb.throat_area_m2 * (op.pc_bar * 1e5 - comb.ambient_pa) / c_star_m_s(op.mr)
    return {"GOX": m_tot * op.mr / (1 + op.mr), "GH2": m_tot / (1 + op.mr)}


def integrate_truth(
    spec: SimSpec,
    bench: BenchParams,
    var: Variation | None = None,
    inputs: ArtefactInputs | None = None,
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Run the compiled integrator: (truth rows in :func:`truth_channels` order, internal rows,
    Newton solves that did not converge, Newton iterations in all). ``bench`` holds the true
    parameters (already varied for a realistic test); ``var`` the supply and inlet variation;
    ``inputs`` the input artefacts (``spec`` then has their duration)."""
    bp = np.stack([pack_branch(b, bench) for b in bench.branches])
    g = _globals(spec, bench, var, inputs)
    faults = fault_table(spec.faults, spec.ignition_s)
    n, dt_s, n_sub = spec.n_samples, 1.0 / spec.rate_hz, spec.substeps
    tol, max_newton = spec.newton_tol, 30
    key: tuple[object, ...] | None = None
    if _REUSE.depth > 0:
        # the kernel's inputs, exactly: the kernel is a pure function of them
        key = (bp.shape, bp.tobytes(), g.tobytes(), faults.shape, faults.tobytes(), n, dt_s,
               n_sub, tol, max_newton)  # fmt: skip
        with _CACHE_LOCK:
            hit = _TRUTH_CACHE.get(key)
            if hit is not None:
                _TRUTH_CACHE.move_to_end(key)
        if hit is not None:
            return hit[0].copy(), hit[1].copy(), hit[2], hit[3]
    truth = np.empty((len(truth_channels()), n))
    aux = np.empty((len(SECTIONS) * N_BRANCH_AUX + len(_COMBUSTION_INTERNAL), n))
    failures, iterations = run_kernel(bp, g, faults, n, dt_s, n_sub, tol, max_newton, truth, aux)
    out = (truth, aux, int(failures), int(iterations))
    if key is not None and truth.nbytes + aux.nbytes <= TRUTH_CACHE_BYTES:
        with _CACHE_LOCK:
            _TRUTH_CACHE[key] = out
            _TRUTH_CACHE.move_to_end(key)
            while sum(v[0].nbytes + v[1].nbytes for v in _TRUTH_CACHE.values()) > (
                TRUTH_CACHE_BYTES
            ):
                _TRUTH_CACHE.popitem(last=False)
        return truth.copy(), aux.copy(), out[2], out[3]
    return out


#: Bytes of integrated truth kept for :func:`reuse_truth` (the least recently used goes first;
#: one 32 s test at 1 kHz is about 16 MB).
TRUTH_CACHE_BYTES = 128 * 2**20


class _Reuse(threading.local):
    depth = 0  # > 0 inside reuse_truth() (per thread)


_REUSE = _Reuse()
_CACHE_LOCK = threading.Lock()
_TRUTH_CACHE: OrderedDict[tuple[object, ...], tuple[np.ndarray, np.ndarray, int, int]] = (
    OrderedDict()
)


@contextlib.contextmanager
def reuse_truth() -> Iterator[None]:
    """Within the block, :func:`integrate_truth` (and so :func:`simulate`) returns a copy of
    the stored result of an earlier call with the same kernel inputs instead of integrating
    again: the kernel is a pure function of its inputs (bench, operating point, sequence,
    component faults, time base), and the seed only enters the sensor noise, added after it.
    An ideal-profile benchmark integrates the same few truths for every seed (one per cell;
    sensor faults and nominal runs share one). The stored results (at most
    :data:`TRUTH_CACHE_BYTES`) outlive the block, for the next job of the same worker;
    :func:`clear_truth_cache` drops them. Outputs are bit for bit those of a fresh
    integration."""
    _REUSE.depth += 1
    try:
        yield
    finally:
        _REUSE.depth -= 1


def clear_truth_cache() -> None:
    """Drop every truth stored by :func:`reuse_truth`."""
    with _CACHE_LOCK:
        _TRUTH_CACHE.clear()


def _prepare(
    spec: SimSpec, bench: BenchParams | None
) -> tuple[SimSpec, BenchParams, Variation | None, ArtefactInputs | None]:
    """The spec with the input artefacts' duration, the test's true bench (varied, with an
    artefact's inlet water), its variation and its input artefacts."""
    bench = bench or default_bench()
    var = draw_variation(spec.profile, spec.seed, bench, spec.ranges, spec.structure)
    if var is not None:
        bench = varied_bench(bench, var)
    if not spec.artefacts:
        return spec, bench, var, None
    inputs = artefact_inputs(
        spec.artefacts, spec.duration_s, spec.seed, bench.sequence.shutdown_before_end_s
    )
    if inputs.water_in_k is not None:
        water = WaterProps(water_density_kg_m3(inputs.water_in_k), bench.water.cp_j_kg_k)
        bench = replace(bench, water_in_k=inputs.water_in_k, water=water)
        if var is not None:
            var = replace(var, water_in_k=inputs.water_in_k)
    return replace(spec, duration_s=inputs.duration_s), bench, var, inputs


def simulate(spec: SimSpec, bench: BenchParams | None = None) -> SimResult:
    """Simulate one test (see :class:`SimSpec`); deterministic for a given spec and seed.

    ``bench`` is the a-priori bench; a realistic profile simulates a variation of it drawn from
    the seed (:attr:`SimResult.params` holds the true parameters of the test)."""
    _check_spec(spec)
    given = spec
    spec, bench, var, inputs = _prepare(spec, bench)
    truth_rows, aux_rows, failures, iterations = integrate_truth(spec, bench, var, inputs)
    order = truth_channels()
    index = {c: i for i, c in enumerate(order)}
    truth_data = truth_rows[[index[c] for c in ALL_CHANNELS]]
    n = spec.n_samples
    t = np.arange(n) / spec.rate_hz - spec.ignition_s
    feed_nom = _feed_nominal(spec, bench)
    sigma = {c: _sigma(c, bench, feed_nom, var) for c in ALL_CHANNELS}
    measured = _measure(spec, bench, t, truth_data, var, feed_nom, sigma)
    extra = _extra(spec, var)
    t_rec, channels = t, ALL_CHANNELS
    if inputs is not None:
        t_rec, measured, channels, dq = apply_record_artefacts(
            t, measured, ALL_CHANNELS, spec.artefacts,
            seed=spec.seed, rate_hz=spec.rate_hz, sigma=sigma,
        )  # fmt: skip
        extra["artefacts"] = list(spec.artefacts)
        extra["data_quality"] = {**inputs.truth(), **dq}
    meta = TestMeta(
        campaign=spec.campaign,
        test_id=spec.test_id,
        ignition_s=spec.ignition_s,
        nominal=not spec.faults,
        operating_point=spec.operating_point,
        faults=spec.faults,
        extra=extra,
    )
    truth = TestRecord(t, truth_data, ALL_CHANNELS, meta)
    internal_names = (
        tuple(f"{s}.{sig}" for s in SECTIONS for sig in INTERNAL_SIGNALS)
        + _COMBUSTION_INTERNAL
        + ("supply.Q",)
    )
    supply_q = truth_rows[[index[branch_channel(s, "Q")] for s in SECTIONS]].sum(axis=0)
    internal = TestRecord(t, np.vstack([aux_rows, supply_q]), internal_names, meta)
    return SimResult(
        given,
        TestRecord(t_rec, measured, channels, meta),
        truth,
        internal,
        bench,
        failures,
        iterations,
    )


def supply_pressure_pa(spec: SimSpec, bench: BenchParams | None = None) -> np.ndarray:
    """The water supply pressure [Pa] the simulation of ``spec`` runs with (the kernel's law,
    with the profile's drift and ripple and a ``blowdown``), at the regular samples of its
    record (file time ``k / rate_hz``; a ``long`` or ``two-burn`` record's full length)."""
    spec, bench, var, inputs = _prepare(spec, bench)
    g = _globals(spec, bench, var, inputs)
    return np.array([_supply_pa(k / spec.rate_hz, g) for k in range(spec.n_samples)])


def _extra(spec: SimSpec, var: Variation | None) -> dict[str, object]:
    """``meta.extra`` of a simulated test (the ideal profile's keys are frozen)."""
    extra: dict[str, object] = {
        "generator": "workbench.sim",
        "seed": spec.seed,
        "rate_hz": spec.rate_hz,
    }
    if spec.profile != IDEAL:
        extra["profile"] = spec.profile
    if var is not None:
        extra.update(var.summary())
        if var.structure is not None:
            st = var.structure
            extra["structure"] = {"gas_exponent": dict(st.gas_exponent),
                                  "water_exponent": dict(st.water_exponent)}  # fmt: skip
        if var.slow_rates_hz:
            extra["channel_rates_hz"] = dict(var.slow_rates_hz)
    if spec.throttle is not None:
        to = spec.throttle.to
        extra["throttle"] = {"at_s": spec.throttle.at_s, "ramp_s": spec.throttle.ramp_s,
                             "pc_bar": to.pc_bar, "mr": to.mr}  # fmt: skip
    return extra


def _sigma(
    name: str, bench: BenchParams, feed_nom: dict[str, float], var: Variation | None
) -> float:
    """Noise 1 sigma of channel ``name`` in this test [SI] (the realistic scale applied)."""
    sigma = noise_sigma(name, bench, feed_nom)
    if var is not None:
        sigma *= var.noise_scale[name]
    return sigma


def _ar1(rng: np.random.Generator, n: int, a: float) -> np.ndarray:
    """A stationary AR(1) process of unit variance, ``x[k] = a x[k-1] + sqrt(1 - a^2) e[k]``."""
    from scipy.signal import lfilter

    e = rng.standard_normal(n)
    if n < 2:
        return e
    y, _ = lfilter([math.sqrt(1.0 - a * a)], [1.0, -a], e[1:], zi=[a * e[0]])
    return np.concatenate(([e[0]], y))


def _structured(name: str, u: np.ndarray, t: np.ndarray, dt_s: float, var: Variation) -> np.ndarray:
    """The bench-like sensor of ``name`` on true samples ``u`` (test time ``t``): the wall
    thermocouple's slow drift, two lags, the outlet probe's delay, the gain error."""
    st = var.structure
    assert st is not None
    section, signal = name.split(".", 1)
    if signal == "T_wall":
        amp_k, tau_s = st.wall_drift[section]
        u = u + amp_k * (1.0 - np.exp(-np.maximum(t, 0.0) / tau_s))
    y = first_order_lag(u, dt_s, var.lag_s.get(name, 0.0))
    y = first_order_lag(y, dt_s, st.lag2_s.get(name, 0.0))
    if st.delay_s.get(name, 0.0) > 0.0:
        y = delayed(y, st.delay_s[name] / dt_s)
    if signal.startswith("T"):
        return 273.15 + st.gain[name] * (y - 273.15)
    return st.gain[name] * y


def _measure(
    spec: SimSpec,
    bench: BenchParams,
    t: np.ndarray,
    truth: np.ndarray,
    var: Variation | None,
    feed_nom: dict[str, float],
    sigmas: dict[str, float],
) -> np.ndarray:
    """Sensor outputs of the ``truth`` rows (:data:`ALL_CHANNELS`): lag, noise of ``sigmas``
    (seeded, channel by channel), offsets, MR from the measured flows, the sensor faults, then
    the acquisition of the slow channels (held samples). The bench-like structure (second
    lags, delays, gains, coloured noise from ``[seed, 4]``) replaces the lag and mixes the
    white noise with an AR(1) one of the same sigma."""
    rng = np.random.default_rng(spec.seed)
    fault_rng = np.random.default_rng([spec.seed, 1])
    st = var.structure if var is not None else None
    colour_rng = np.random.default_rng([spec.seed, 4]) if st is not None else None
    dt_s = 1.0 / spec.rate_hz
    out = np.empty_like(truth)
    for i, name in enumerate(ALL_CHANNELS):
        if st is not None and var is not None:
            y = _structured(name, truth[i], t, dt_s, var)
        else:
            tau_s = lag_tau_s(name, bench) if var is None else var.lag_s.get(name, 0.0)
            y = first_order_lag(truth[i], dt_s, tau_s)
        sigma = sigmas[name]
        if spec.noise and sigma > 0:
            white = rng.normal(0.0, sigma, y.size)
            if st is not None and colour_rng is not None:
                share, tau_c = st.coloured[name]
                red = _ar1(colour_rng, y.size, math.exp(-dt_s / tau_c))
                white = math.sqrt(1.0 - share) * white + math.sqrt(share) * sigma * red
            y = y + white
        if var is not None:
            y = y + var.offsets.get(name, 0.0)
        out[i] = y
    i_mr = ALL_CHANNELS.index("chamber.MR")
    q_ox = out[ALL_CHANNELS.index("GOX.Q")]
    q_f = out[ALL_CHANNELS.index("GH2.Q")]
    burning = q_f > bench.sensors.mr_min_flow_frac * feed_nom["GH2"]
    out[i_mr] = np.where(burning, q_ox / np.where(burning, q_f, 1.0), 0.0)
    for f in spec.faults:
        if f.is_sensor_fault:
            assert f.channel is not None
            i = ALL_CHANNELS.index(f.channel)
            out[i] = apply_sensor_fault(out[i], t, f, fault_rng)
    if var is not None and var.slow_rates_hz:
        out = hold_slow_channels(out, ALL_CHANNELS, spec.rate_hz, var.slow_rates_hz)
    return out
