"""Ready-made campaigns: the demo archive ``campaign_2014`` and the default test sequence.

``campaign_2014`` (after the ATAC-HRM high mixture ratio campaign of the paper): five nominal
firings at different operating points and one firing for each failure kind (L1, L2, L3) and two
sensor faults, durations 60-150 s like real firings. Fully reproducible from ``seed``.
"""

from __future__ import annotations

import datetime as dt

import numpy as np

from workbench.errors import WorkbenchError
from workbench.record import Fault, OperatingPoint
from workbench.sim.profile import REALISTIC, ThrottleStep
from workbench.sim.simulator import SimSpec

__all__ = [
    "PRESETS",
    "campaign_2014",
    "campaign_2015_realistic",
    "default_specs",
    "preset_specs",
    "PRESET_INFO",
]


def campaign_2014(rate_hz: float = 100.0, seed: int = 2014) -> tuple[SimSpec, ...]:
    """The demo campaign's tests (see the module docstring and ``docs/model.md``)."""
    op = OperatingPoint
    rows: list[tuple[str, float, OperatingPoint, tuple[Fault, ...], str]] = [
        ("T01", 90.0, op(30.0, 4.5), (), "nominal, reference operating point"),
        ("T02", 60.0, op(25.0, 4.0), (), "nominal, low Pc"),
        ("T03", 120.0, op(35.0, 5.0), (), "nominal, high Pc"),
        ("T04", 150.0, op(30.0, 5.5), (), "nominal, high MR, long firing"),
        ("T05", 80.0, op(28.0, 4.2), (), "nominal"),
        (
            "T06",
            90.0,
            op(30.0, 4.5),
            (Fault("L1", "GH2", 40.0, 0.01, 0.3),),
            "L1 GH2 valve obstruction, mid, quick",
        ),
        (
            "T07",
            90.0,
            op(30.0, 4.5),
            (Fault("L2", "V2", 35.0, 2.0, 0.3),),
            "L2 V2 outlet orifice obstruction, mid, slow",
        ),
        (
            "T08",
            60.0,
            op(30.0, 4.5),
            (Fault("L3", "V2", 18.0, 0.01, 0.5),),
            "L3 V2 cavity-1 leak, max, quick",
        ),
        (
            "T09",
            100.0,
            op(32.0, 4.8),
            (Fault("L3", "V2", 50.0, 2.0, 0.1),),
            "L3 V2 cavity-1 leak, low, slow",
        ),
        (
            "T10",
            80.0,
            op(30.0, 4.5),
            (Fault("drift", "V3", 30.0, 0.0, 0.05, channel="V3.T_out"),),
            "sensor fault: V3.T_out drifts 0.05 K/s",
        ),
        (
            "T11",
            70.0,
            op(30.0, 4.5),
            (
                Fault("stuck", "V1", 25.0, 0.0, 0.0, channel="V1.P2"),
                Fault("dropout", "M", 40.0, 0.0, 0.02, channel="M.Q"),
            ),
            "sensor faults: V1.P2 stuck, M.Q drops 2 % of its samples",
        ),
    ]
    return tuple(
        SimSpec(
            test_id=tid,
            duration_s=dur,
            rate_hz=rate_hz,
            seed=seed + k,
            operating_point=point,
            faults=faults,
            campaign="campaign_2014",
            description=text,
        )
        for k, (tid, dur, point, faults, text) in enumerate(rows)
    )


def campaign_2015_realistic(rate_hz: float = 500.0, seed: int = 2015) -> tuple[SimSpec, ...]:
    """A bench-like campaign with the realistic profile: 60 s firings, six nominal ones at
    different operating points (T06 with a throttle step 28 -> 36 bar at 30 s), L3 leaks on V1
    and V3 at low, mid and max, quick and slow, one L2 on V2 and three sensor faults. Each test
    draws its own orifice coefficients, supply, inlet temperature, offsets, noise and lags."""
    op = OperatingPoint
    nominal = [
        (op(30.0, 4.5), "nominal, reference operating point"),
        (op(25.0, 4.0), "nominal, low Pc"),
        (op(36.0, 4.8), "nominal, high Pc, high MR"),
        (op(27.0, 4.6), "nominal"),
        (op(33.0, 4.2), "nominal"),
    ]
    rows: list[tuple[OperatingPoint, tuple[Fault, ...], str, ThrottleStep | None]] = [
        (point, (), text, None) for point, text in nominal
    ]
    rows.append(
        (op(28.0, 4.5), (), "nominal, throttle step 28 -> 36 bar at 30 s",
         ThrottleStep(30.0, op(36.0, 4.5), 1.0))
    )  # fmt: skip
    points = [op(30.0, 4.5), op(27.0, 4.3), op(34.0, 4.7)]
    k = 0
    for section in ("V1", "V3"):
        for transient, ramp_s in (("quick", 0.01), ("slow", 2.0)):
            for level, intensity in (("low", 0.1), ("mid", 0.3), ("max", 0.5)):
                onset = 20.0 + 5.0 * (k % 3)
                fault = Fault("L3", section, onset, ramp_s, intensity)
                text = f"L3 {section} cavity-1 leak, {level}, {transient}"
                rows.append((points[k % 3], (fault,), text, None))
                k += 1
    rows += [
        (op(31.0, 4.4), (Fault("L2", "V2", 25.0, 2.0, 0.3),), "L2 V2 outlet obstruction, mid, slow",
         None),
        (op(30.0, 4.5), (Fault("drift", "V3", 20.0, 0.0, 0.05, channel="V3.T_out"),),
         "sensor fault: V3.T_out drifts 0.05 K/s", None),
        (op(29.0, 4.6), (Fault("stuck", "V1", 25.0, 0.0, 0.0, channel="V1.P2"),),
         "sensor fault: V1.P2 stuck", None),
        (op(32.0, 4.4), (Fault("bias", "M", 30.0, 0.01, 0.05, channel="M.Q"),),
         "sensor fault: M.Q bias +0.05 kg/s", None),
    ]  # fmt: skip
    return tuple(
        SimSpec(
            test_id=f"R{n + 1:02d}",
            duration_s=60.0,
            rate_hz=rate_hz,
            seed=seed + n,
            operating_point=point,
            faults=faults,
            campaign="campaign_2015_realistic",
            description=text,
            profile=REALISTIC,
            throttle=step,
        )
        for n, (point, faults, text, step) in enumerate(rows)
    )


#: campaign-level metadata of each preset: (description, date)
PRESET_INFO: dict[str, tuple[str, dt.date]] = {
    "campaign_2014": (
        "ATAC-HRM high mixture ratio tests (simulated demo archive)",
        dt.date(2014, 6, 12),
    ),
    "campaign_2015_realistic": (
        "bench-like campaign: test-to-test variation, operating points, a throttle step "
        "(simulated, realistic profile)",
        dt.date(2015, 5, 20),
    ),
}
PRESETS = {"campaign_2014": campaign_2014, "campaign_2015_realistic": campaign_2015_realistic}


def preset_specs(
    name: str, rate_hz: float | None = None, seed: int | None = None
) -> tuple[SimSpec, ...]:
    """The tests of preset ``name`` (rate and base seed overridable)."""
    if name not in PRESETS:
        raise WorkbenchError(None, f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    kwargs: dict[str, float | int] = {}
    if rate_hz is not None:
        kwargs["rate_hz"] = rate_hz
    if seed is not None:
        kwargs["seed"] = seed
    return PRESETS[name](**kwargs)  # type: ignore[arg-type]


def default_specs(
    n_tests: int,
    duration_s: float,
    rate_hz: float,
    seed: int,
    faults: tuple[Fault, ...],
    campaign: str,
    profile: str = "ideal",
) -> tuple[SimSpec, ...]:
    """``n_tests`` tests ``T01``...; the first at the reference point (30 bar, MR 4.5), the
    others at operating points drawn from the seed (Pc 25-35 bar, MR 4.0-5.5); every test
    carries ``faults`` and runs the simulation ``profile``; test ``k`` has seed ``seed + k``."""
    specs = []
    for k in range(n_tests):
        if k == 0:
            point = OperatingPoint(30.0, 4.5)
        else:
            rng = np.random.default_rng([seed, k])
            point = OperatingPoint(
                round(float(rng.uniform(25.0, 35.0)) * 2) / 2,
                round(float(rng.uniform(4.0, 5.5)), 2),
            )
        specs.append(
            SimSpec(
                test_id=f"T{k + 1:02d}",
                duration_s=duration_s,
                rate_hz=rate_hz,
                seed=seed + k,
                operating_point=point,
                faults=faults,
                campaign=campaign,
                profile=profile,
            )
        )
    return tuple(specs)
