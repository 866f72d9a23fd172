"""What a calibration can detect: per diagnoser and branch, the CUSUM design (lambda, delta),
the false alarms per firing cross-validated over the nominal tests, and the smallest L3 leak
and L2 obstruction detected within 1 s and within 10 s.

**Response to a failure.** The bench model (:mod:`workbench.sim`, ideal profile, at the
campaign's mean operating point and rate, sensor noise on with one seed for both runs) is run
twice with the calibrated settings: once nominal, once with the failure at
``REFERENCE_INTENSITY`` (50 %, quick) on every branch at once. The difference of the two
residuals, ``dr(t)``, is the failure's effect on the residual (the filters' own adaptation
included; the shared noise cancels to first order, and a noise-free run cannot be used: its
steady channels repeat exactly, which the filters take for held samples of a slower
acquisition); for an intensity ``i`` it is linearised as ``(i / 0.5) dr(t)``. For the redlines
the same is done on each channel's normalised deviation ``(y - y_hat) / band``.

**Delay.** The CUSUM (paper Eq. 12) on the expected residual ``mu0 + a dr`` grows by
``a dr - delta`` per sample; it alarms when ``S > lambda delta`` and the rule has held
``persist_s``. For a constant shift ``nu`` this is the textbook ``n = lambda delta /
(nu - delta)`` samples: delay ``= lambda delta / ((nu - delta) rate) + persist_s``, and no
detection at all when ``nu <= delta``. The sums are run on ``dr(t)`` as simulated (a filter
that absorbs a failure gives a shift that decays). A redline alarms when a channel's
normalised deviation has stayed beyond 1 for ``min_time_s``. The smallest intensity detected
within a horizon is found by bisection on ``i`` in (0, 1].

**False alarms, cross-validated.** Each nominal test is left out in turn, the settings are
calibrated on the others (same options), and the alarm events (rising edges of the flag) on
the left-out test are counted: their mean is the out-of-sample figure; the in-sample figure
runs the final settings on the tests they were calibrated on.

**Warnings.** ``"<diagnoser>/<branch> is effectively disabled: ..."`` when a 50 % L3 leak is
not detected within 10 s, or when ``lambda`` exceeds ``LAMBDA_PER_HZ * rate * sigma / delta``:
beyond it a shift of 5 sigma of the residual needs more than a second to alarm.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.channels import BRANCH_SIGNALS, SECTIONS
from workbench.diag.base import Status
from workbench.diag.registry import REGISTRY
from workbench.diag.run import run_diagnosers
from workbench.diag.settings import Settings
from workbench.record import Fault, TestRecord
from workbench.vocabulary import alarm_events

__all__ = [
    "Capability",
    "add_design",
    "redline_notes",
    "HORIZONS_S",
    "LAMBDA_PER_HZ",
    "REFERENCE_INTENSITY",
    "capability",
    "capability_lines",
    "cusum_delay",
    "design_warning",
    "loo_false_alarms",
    "smallest_detected",
]

#: Detection horizons [s] reported.
HORIZONS_S = (1.0, 10.0)
#: Intensity of the simulated failure the response is linearised from.
REFERENCE_INTENSITY = 0.5
#: lambda beyond LAMBDA_PER_HZ * rate * sigma / delta: a 5-sigma shift takes more than 1 s.
LAMBDA_PER_HZ = 4.5
#: Failures whose smallest detected intensity is reported (L3 leak, L2 outlet obstruction).
FAILURES = ("L3", "L2")
_RESPONSE_SEED = 20_141  # the simulated runs behind the failure responses
_ONSET_AFTER_ARMING_S = 1.0  # after the redlines have settled and the references are set [s]


@dataclass(frozen=True)
class Capability:
    """What one diagnoser on one branch can detect (intensities as shares, 0..1)."""

    key: str
    lambda_: float = math.nan
    delta: float = math.nan
    false_alarms_in_sample: float = math.nan  # alarm events per firing
    false_alarms_loo: float = math.nan  # out of sample (NaN: fewer than two nominal tests)
    smallest: Mapping[str, tuple[float | None, ...]] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def line(self) -> str:
        """One line: ``PI/V2  lambda 2.3 delta 4.6e-06  FA/firing 0 (LOO 0)  L3 >= 12 % in
        1 s, >= 4 % in 10 s  L2 ...``."""
        parts = [f"{self.key:<11}"]
        if math.isfinite(self.lambda_):
            parts.append(f"lambda {self.lambda_:.3g} delta {self.delta:.3g}")
        loo = "n/a" if math.isnan(self.false_alarms_loo) else f"{self.false_alarms_loo:.2g}"
        parts.append(f"FA/firing {self.false_alarms_in_sample:.2g} (LOO {loo})")
        for kind, found in self.smallest.items():
            text = ", ".join(
                (f">= {100 * v:.0f} %" if v is not None else "none <= 100 %") + f" in {h:g} s"
                for v, h in zip(found, HORIZONS_S, strict=True)
            )
            parts.append(f"{kind} {text}")
        return "  ".join(parts)


def loo_false_alarms(
    records: Sequence[TestRecord], calibrate_on: Callable[[Sequence[TestRecord]], Settings]
) -> dict[str, float]:
    """``key -> mean alarm events`` on each nominal test with settings calibrated on the others
    (``calibrate_on``); empty with fewer than two tests."""
    if len(records) < 2:
        return {}
    total: dict[str, int] = {}
    for i, rec in enumerate(records):
        s = calibrate_on([r for j, r in enumerate(records) if j != i])
        for tr in run_diagnosers(rec, s, workers=1):
            total[tr.key] = total.get(tr.key, 0) + alarm_events(tr.flag)
    return {k: v / len(records) for k, v in total.items()}


def cusum_delay(
    dr: np.ndarray, rate_hz: float, delta: float, lam: float, persist_s: float, scale: float
) -> float:
    """Seconds from the onset until the CUSUM on the expected residual ``mu0 + scale dr``
    alarms (``inf``: never within ``dr``)."""
    h = lam * delta
    s1 = s2 = 0.0
    need = max(int(math.ceil(persist_s * rate_hz - 1e-9)), 0)
    above = 0
    for k, d in enumerate(scale * dr):
        s1 = max(s1 + d - delta, 0.0)
        s2 = max(s2 - d - delta, 0.0)
        above = above + 1 if (s1 > h or s2 > h) else 0
        if above > need:
            return (k + 1) / rate_hz
    return math.inf


def redline_delay(dz: np.ndarray, rate_hz: float, min_time_s: float, scale: float) -> float:
    """Seconds from the onset until a channel's normalised deviation ``scale dz[j]`` (rows:
    channels) has stayed beyond 1 for ``min_time_s`` (``inf``: never)."""
    need = max(int(math.ceil(min_time_s * rate_hz - 1e-9)), 1)
    out = np.abs(scale * dz) > 1.0
    best = math.inf
    for row in out:
        run = 0
        for k, o in enumerate(row):
            run = run + 1 if o else 0
            if run >= need:
                best = min(best, (k + 1) / rate_hz)
                break
    return best


def smallest_detected(delay: Callable[[float], float], horizon_s: float) -> float | None:
    """Smallest intensity in (0, 1] whose ``delay(intensity)`` is at most ``horizon_s``
    (bisection to 0.5 %; ``None`` when even 100 % is not detected in time)."""
    if delay(1.0) > horizon_s:
        return None
    lo, hi = 0.0, 1.0
    while hi - lo > 0.005:
        mid = 0.5 * (lo + hi)
        if delay(mid) <= horizon_s:
            hi = mid
        else:
            lo = mid
    return hi


def design_warning(key: str, lam: float, delta: float, sigma: float, rate_hz: float) -> str | None:
    """The warning when ``lambda`` is beyond the documented bound, else ``None``."""
    bound = LAMBDA_PER_HZ * rate_hz * sigma / delta
    if lam > bound:
        return (
            f"{key} is effectively disabled: lambda = {lam:.3g} exceeds {bound:.3g} "
            f"({LAMBDA_PER_HZ:g} x rate x sigma / delta: a 5-sigma shift of its residual takes "
            "more than 1 s to alarm)"
        )
    return None


def _operating_point(records: Sequence[TestRecord]) -> tuple[float, float]:
    pc: list[float] = []
    mr: list[float] = []
    for r in records:
        for ch, out in (("chamber.Pc", pc), ("chamber.MR", mr)):
            if ch in r:
                v = np.asarray(r[ch])
                v = v[np.isfinite(v)]
                if v.size:
                    out.append(float(np.median(v)))
    return (
        float(np.mean(pc)) / 1e5 if pc else 30.0,
        float(np.mean(mr)) if mr else 4.5,
    )


def _responses(
    settings: Settings, pc_bar: float, mr: float
) -> tuple[float, dict[str, dict[str, np.ndarray]]]:
    """The failure responses: ``kind -> key -> dr`` after the onset (CUSUM: residual; redline:
    normalised deviation per channel, rows), and the onset [s]."""
    from workbench.diag.redlines import normalised_deviations
    from workbench.record import OperatingPoint
    from workbench.sim import SimSpec, simulate

    g = settings.general
    settle = (
        max((float(b.settle_s) for b in settings.table("redline").values()), default=0.0)
        if "redline" in settings.diagnosers
        else 0.0
    )
    # the CUSUM diagnosers test against each test's own reference: the failure starts after
    # the latest reference window can have closed (settle bound + window length)
    for name in settings.diagnosers:
        for b in settings.table(name).values():
            ref_s = float(getattr(b, "ref_s", 0.0))
            window = float(getattr(b, "settle_max_s", 0.0)) + (
                ref_s if math.isfinite(ref_s) else 0.0
            )
            settle = max(settle, window)
    onset = g.start_s + settle + _ONSET_AFTER_ARMING_S
    duration = onset + max(HORIZONS_S) + g.end_margin_s + 0.5
    point = OperatingPoint(pc_bar, mr)

    def sim(faults: tuple[Fault, ...]) -> TestRecord:
        spec = SimSpec(
            test_id="capability",
            duration_s=duration,
            rate_hz=g.rate_hz,
            operating_point=point,
            faults=faults,
            # with sensor noise, one seed for both runs: the failure's response is their
            # difference (the noise cancels to first order). A noise-free run would not do:
            # its steady channels repeat exactly, which the filters take for held samples.
            seed=_RESPONSE_SEED,
        )
        return simulate(spec).record

    def series(rec: TestRecord) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        after = rec.t >= onset
        for tr in run_diagnosers(rec, settings, workers=1):
            if REGISTRY[tr.diagnoser].has_cusum:
                r = np.where(tr.status == Status.OK, tr.residual, np.nan)
                out[tr.key] = r[after]
            elif tr.diagnoser == "redline":
                s = settings.get("redline", tr.section)
                z = normalised_deviations(s, tr.section, rec, g)
                out[tr.key] = np.where(np.isfinite(z), z, 0.0)[:, after]
        return out

    base = series(sim(()))
    responses: dict[str, dict[str, np.ndarray]] = {}
    for kind in FAILURES:
        faults = tuple(Fault(kind, sec, onset, 0.01, REFERENCE_INTENSITY) for sec in SECTIONS)
        hit = series(sim(faults))
        responses[kind] = {
            k: np.nan_to_num(hit[k] - base[k]) for k in hit if k in base and hit[k].size
        }
    return onset, responses


def capability(
    settings: Settings,
    records: Sequence[TestRecord],
    calibrate_on: Callable[[Sequence[TestRecord]], Settings] | None = None,
    false_alarms: Mapping[str, tuple[float, float]] | None = None,
) -> list[Capability]:
    """Per diagnoser and branch the settings enable: design, false alarms (in sample on
    ``records``; leave-one-out when ``calibrate_on`` is given and there are two tests or
    more), smallest L3 and L2 detected within each of ``HORIZONS_S`` and the warnings.

    ``false_alarms`` (``key -> (in sample, LOO)`` events per firing, as the calibration guard
    measured them: :meth:`workbench.diag.guard.Guarded.false_alarms`) replaces those runs;
    its sensor relations get a line each too (design and false alarms)."""
    g = settings.general
    n = max(len(records), 1)
    in_sample: dict[str, float] = {}
    loo: dict[str, float] = {}
    if false_alarms is not None:
        in_sample = {k: v[0] for k, v in false_alarms.items()}
        loo = {k: v[1] for k, v in false_alarms.items()}
    else:
        for rec in records:
            for tr in run_diagnosers(rec, settings, workers=1):
                in_sample[tr.key] = in_sample.get(tr.key, 0) + alarm_events(tr.flag) / n
        loo = loo_false_alarms(records, calibrate_on) if calibrate_on is not None else {}
    _, responses = _responses(settings, *_operating_point(records))
    out = []
    for name in settings.diagnosers:
        cls = REGISTRY[name]
        for sec, block in settings.table(name).items():
            key = f"{name}/{sec}"
            warnings: list[str] = []
            smallest: dict[str, tuple[float | None, ...]] = {}
            for kind in FAILURES:
                dr = responses.get(kind, {}).get(key)
                if dr is None:
                    continue
                if cls.has_cusum:

                    def delay(i: float, dr: np.ndarray = dr, b: Any = block) -> float:
                        a = i / REFERENCE_INTENSITY
                        return cusum_delay(dr, g.rate_hz, b.delta, b.lambda_, b.persist_s, a)
                else:

                    def delay(i: float, dr: np.ndarray = dr, b: Any = block) -> float:
                        a = i / REFERENCE_INTENSITY
                        return redline_delay(dr, g.rate_hz, b.min_time_s, a)

                smallest[kind] = tuple(smallest_detected(delay, h) for h in HORIZONS_S)
            l3 = smallest.get("L3")
            if l3 is not None and (l3[-1] is None or l3[-1] > REFERENCE_INTENSITY):
                warnings.append(
                    f"{key} is effectively disabled: a {100 * REFERENCE_INTENSITY:.0f} % L3 "
                    f"leak is not detected within {max(HORIZONS_S):g} s"
                )
            lam = float(getattr(block, "lambda_", math.nan))
            delta = float(getattr(block, "delta", math.nan))
            if cls.has_cusum:
                w = design_warning(key, lam, delta, float(block.sigma), g.rate_hz)
                if w:
                    warnings.append(w)
            out.append(
                Capability(
                    key=key,
                    lambda_=lam,
                    delta=delta,
                    false_alarms_in_sample=in_sample.get(key, 0.0),
                    false_alarms_loo=loo.get(key, math.nan),
                    smallest=smallest,
                    warnings=tuple(warnings),
                )
            )
    relations = settings.sensor.relations if settings.sensor is not None else {}
    for key, r in relations.items():
        if key in in_sample:
            out.append(Capability(key, r.lambda_, r.delta, in_sample[key], loo.get(key, math.nan)))
    return out


def capability_lines(caps: Sequence[Capability]) -> list[str]:
    """The report as text lines: one per diagnoser and branch, then one per warning."""
    lines = [c.line() for c in caps]
    lines += [f"warning: {w}" for c in caps for w in c.warnings]
    return lines


def redline_notes(settings: Settings, n_tests: int) -> list[str]:
    """What the redline models left out, per branch: a regressor of a signal with a zero
    slope was left out, for too few nominal tests (Pc needs 4, MR 5) or because it was
    constant over them."""
    from workbench.diag import oppoint as op
    from workbench.diag.redlines import TEMPERATURES

    if "redline" not in settings.diagnosers:
        return []
    need = {"Pc": 4, "MR": 5}
    out = []
    for sec, s in settings.table("redline").items():
        if all(math.isinf(s.band(sig)) for sig in BRANCH_SIGNALS):
            continue
        left: dict[str, list[str]] = {}
        for sig, regs in op.REGRESSORS.items():
            for r in regs:
                if s.slope(sig, r) == 0.0 and math.isfinite(s.band(sig)):
                    left.setdefault(r, []).append(sig)
        for r, sigs in left.items():
            why = (
                f"{n_tests} nominal test(s), {need[r]} needed"
                if r in need and n_tests < need[r]
                else "constant over the nominal tests"
            )
            kind = "temperature" if set(sigs) <= set(TEMPERATURES) else "signal"
            out.append(
                f"redline/{sec}: {r} left out of the {kind} models of {', '.join(sigs)} ({why})"
            )
    return out


def add_design(rows: list[dict[str, Any]], settings: Settings) -> list[dict[str, Any]]:
    """Calibration-report rows (``key`` = ``"<diagnoser>/<branch>"``) with ``lambda``,
    ``delta`` and ``warning`` (:func:`design_warning`, ``""`` when none) added for every
    residual with a CUSUM."""
    g = settings.general
    for row in rows:
        name, sec = str(row["key"]).split("/", 1)
        if not REGISTRY[name].has_cusum:
            continue
        b = settings.get(name, sec)
        row["lambda"], row["delta"] = float(b.lambda_), float(b.delta)
        row["warning"] = design_warning(row["key"], b.lambda_, b.delta, b.sigma, g.rate_hz) or ""
    return rows
