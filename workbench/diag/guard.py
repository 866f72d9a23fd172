"""Calibration that refuses to ship a false alarm.

Every **unit** of the settings is checked on the nominal tests: a diagnoser's CUSUM on one
branch (``KF-T/V2``), one redlined channel (``redline/V2.T_out``) and a sensor relation on
one branch (``energy/V2``). Each is run on the tests it was calibrated on (in sample) and,
when a leave-one-out calibration is given, on each nominal test with the settings calibrated
on the others (out of sample). From each firing the guard keeps the alarm events and the
**peak**: the largest factor of the unit's threshold its statistic reached and held for the
unit's persistence (CUSUM: ``max(S1, S2) / (lambda delta)``, held ``persist_s``; redline:
``|y - y_hat| / half_width``, held ``min_time_s``). A CUSUM's sums do not depend on
``lambda`` and a redline's deviation scales with its half-width, so scaling the threshold by
``f`` silences every firing whose peak is below ``f``.

**Policy.** A unit whose alarm events per firing, in sample or out of sample, exceed its
design rate (with fewer than a few hundred tests: any event) is widened by ``WIDEN_MARGIN``
times the largest peak over those firings (its ``lambda``, or its band: the within-firing
envelope and the between-test half-width together), so that it gives 0 events on all of them
with a margin; when that factor exceeds ``MAX_WIDEN`` the unit is disabled instead (CUSUM:
``persist_s = inf``, relation: ``lambda = inf``, redline channel: no band). Each is a warning
naming the unit, the events before, the factor or the disabling, and the number of nominal
tests, so that no settings are written with a false alarm on their own calibration set
without saying so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from workbench.channels import BRANCH_SIGNALS
from workbench.diag.base import Trace
from workbench.diag.registry import REGISTRY
from workbench.diag.run import run_diagnosers
from workbench.diag.settings import Settings
from workbench.record import TestRecord
from workbench.vocabulary import alarm_events

__all__ = [
    "MAX_WIDEN",
    "WIDEN_MARGIN",
    "Guarded",
    "UnitCheck",
    "guard",
    "held_peak",
]

#: The applied factor is this much above the largest peak seen (a new firing is not a copy).
WIDEN_MARGIN = 1.25
#: A unit that needs a wider threshold than this factor is disabled instead: a CUSUM at 4
#: times its designed threshold takes 4 times as long on a large shift, a redline at 4 times
#: its band misses all but gross failures.
MAX_WIDEN = 4.0


@dataclass(frozen=True)
class UnitCheck:
    """One unit on the nominal tests: its alarm events on each firing in sample and left out
    (empty: not cross-validated), the largest peak over them (factor of its threshold), the
    design rate and the factor applied (1: unchanged, inf: disabled)."""

    key: str
    events_in: tuple[int, ...]
    events_loo: tuple[int, ...]
    peak: float
    design: float
    factor: float = 1.0

    @property
    def in_sample(self) -> float:
        """Alarm events per firing on the tests calibrated on (before the guard)."""
        return sum(self.events_in) / max(len(self.events_in), 1)

    @property
    def loo(self) -> float:
        """Alarm events per firing left out (before the guard; NaN: not cross-validated)."""
        return sum(self.events_loo) / len(self.events_loo) if self.events_loo else math.nan

    @property
    def exceeds(self) -> bool:
        """Whether the events per firing, in sample or left out, exceed the design rate."""
        return self.in_sample > self.design or (math.isfinite(self.loo) and self.loo > self.design)


@dataclass(frozen=True)
class Guarded:
    """Settings after the guard, every unit's check and the warnings (one line each)."""

    settings: Settings
    units: tuple[UnitCheck, ...]
    warnings: tuple[str, ...]

    def false_alarms(self) -> dict[str, tuple[float, float]]:
        """``"<unit>/<branch>" -> (in sample, LOO)`` alarm events per firing **after** the
        guard (a widened or disabled unit: 0 on every firing checked, by construction of its
        factor), the figures ``calibrate`` prints. A redline's channels count together, as
        the branch flag: a firing with any channel tripped is one event (trips are latched).
        LOO is NaN when not cross-validated."""
        groups: dict[str, list[UnitCheck]] = {}
        for u in self.units:
            groups.setdefault(u.key.split(".", 1)[0], []).append(u)
        out: dict[str, tuple[float, float]] = {}
        for key, us in groups.items():
            kept = [u for u in us if u.factor == 1.0]
            latched = any("." in u.key for u in us)  # a redline branch's channels
            out[key] = tuple(  # type: ignore[assignment]
                _rate([getattr(u, side) for u in us], [getattr(u, side) for u in kept], latched)
                for side in ("events_in", "events_loo")
            )
        return out


def _rate(every: list[tuple[int, ...]], kept: list[tuple[int, ...]], latched: bool) -> float:
    """Events per firing of a group of units (``kept``: those left unchanged): summed, or
    for ``latched`` channels of one flag, a firing with any of them tripped counts once."""
    n = max((len(e) for e in every), default=0)
    if n == 0:
        return math.nan
    per = [0] * n
    for events in kept:
        for i, e in enumerate(events):
            per[i] = max(per[i], min(e, 1)) if latched else per[i] + e
    return sum(per) / n


def held_peak(x: np.ndarray, t: np.ndarray, hold_s: float) -> float:
    """Largest value ``v`` such that ``x > v`` on a run of samples lasting ``hold_s`` [s]:
    the sliding minimum over ``hold_s`` of ``x``, maximised (NaN read as 0; 0 for no
    sample). With ``hold_s = 0``: the maximum."""
    x = np.where(np.isfinite(x), x, 0.0)
    if x.size == 0:
        return 0.0
    if hold_s > 0.0 and x.size > 1:
        dt = float(np.median(np.diff(t)))
        k = int(math.ceil(hold_s / dt - 1e-9)) + 1 if dt > 0 else 1
        if k > x.size:
            return 0.0
        if k > 1:
            x = _sliding_min(x, k)
    return float(np.max(x))


def _sliding_min(x: np.ndarray, k: int) -> np.ndarray:
    """``min(x[i:i + k])`` for every ``i`` (``x.size - k + 1`` values, ``1 <= k <= x.size``),
    exact: minima over windows of doubling width ``w``, then two overlapping windows of the
    largest ``w <= k`` (O(n log k); a strided ``min(axis=1)`` is O(n k) and 50 x slower)."""
    m: np.ndarray = x
    w = 1
    while 2 * w <= k:
        m = np.minimum(m[:-w], m[w:])  # m[i] = min(x[i:i + 2 w])
        w *= 2
    n = x.size - k + 1
    out: np.ndarray = np.minimum(m[:n], m[k - w : k - w + n])
    return out


def _cusum_peak(tr: Trace, persist_s: float) -> float:
    if not (tr.threshold > 0.0 and math.isfinite(tr.threshold)):
        return 0.0
    s = np.maximum(np.asarray(tr.s1, np.float64), np.asarray(tr.s2, np.float64))
    return held_peak(s / tr.threshold, tr.t, persist_s if math.isfinite(persist_s) else 0.0)


Firing = dict[str, tuple[int, float]]  # unit -> (events, peak) on one firing


def _firing(record: TestRecord, settings: Settings) -> Firing:
    """Every unit's events and peak on one test with ``settings``."""
    from workbench.diag.redlines import normalised_deviations
    from workbench.diag.sensor import sensor_settings_of
    from workbench.diag.sensor.registry import RELATION_CHECKS, run_checks

    g = settings.general
    out: Firing = {}
    for tr in run_diagnosers(record, settings, workers=1):
        if REGISTRY[tr.diagnoser].has_cusum:
            b = settings.get(tr.diagnoser, tr.section)
            out[tr.key] = (alarm_events(tr.flag), _cusum_peak(tr, float(b.persist_s)))
        elif tr.diagnoser == "redline":
            s = settings.get("redline", tr.section)
            gr = g.for_record(float(record.t[-1]))
            armed = (record.t >= g.start_s + s.settle_s) & (record.t < gr.stop_s)
            z = np.abs(normalised_deviations(s, tr.section, record, g))
            for j, sig in enumerate(BRANCH_SIGNALS):
                trip = tr.extra.get(f"trip.{sig}")
                events = alarm_events(trip) if trip is not None else 0
                zj = np.where(armed, z[j], 0.0)
                out[f"{tr.key}.{sig}"] = (events, held_peak(zj, record.t, s.min_time_s))
    if settings.sensor is not None:
        sensor = sensor_settings_of(None, settings)  # the channel noise of the settings
        for tr in run_checks(record, settings, sensor, checks=tuple(RELATION_CHECKS)):
            out[tr.key] = (alarm_events(tr.flag), _cusum_peak(tr, 0.0))
    return out


def _design(settings: Settings, key: str) -> float:
    """The designed alarm events per firing of one unit."""
    name = key.split("/", 1)[0]
    if name == "redline":
        return float(settings.get("redline", key.split("/", 1)[1].split(".")[0]).band_alpha)
    if name in REGISTRY:
        from workbench.diag.registry import cusum_names

        n = sum(len(settings.table(d)) for d in cusum_names(settings.diagnosers))
        return settings.general.target_false_alarms / max(n, 1)
    sensor = settings.sensor
    assert sensor is not None
    return sensor.general.target_false_alarms / max(len(sensor.relations), 1)


def guard(
    settings: Settings,
    records: Sequence[TestRecord],
    calibrate_on: Callable[[Sequence[TestRecord]], Settings] | None = None,
) -> Guarded:
    """Check every unit of ``settings`` on the nominal ``records`` they were calibrated on
    and, with ``calibrate_on`` (a calibration of the same kind, sensor tables included when
    ``settings`` carry them) and two tests or more, leave-one-out; widen or disable what
    false-alarms (module docstring)."""
    n = len(records)
    inside = [_firing(r, settings) for r in records]
    outside: list[Firing] = []
    if calibrate_on is not None and n >= 2:
        for i, rec in enumerate(records):
            others = [r for j, r in enumerate(records) if j != i]
            outside.append(_firing(rec, calibrate_on(others)))
    keys = list(dict.fromkeys(k for f in inside for k in f))
    units: list[UnitCheck] = []
    for key in keys:
        ins = [f[key] for f in inside if key in f]
        outs = [f[key] for f in outside if key in f]
        units.append(
            UnitCheck(
                key=key,
                events_in=tuple(e for e, _ in ins),
                events_loo=tuple(e for e, _ in outs),
                peak=max((p for _, p in ins + outs), default=0.0),
                design=_design(settings, key),
            )
        )
    out = settings
    warnings = few_tests(settings, n)
    checked: list[UnitCheck] = []
    for u in units:
        if u.exceeds:
            factor = WIDEN_MARGIN * max(u.peak, 1.0)
            factor = factor if factor <= MAX_WIDEN else math.inf
            out = _widen(out, u.key, factor)
            warnings.append(_warning(u, factor, n, bool(outside)))
            u = replace(u, factor=factor)
        checked.append(u)
    return Guarded(out, tuple(checked), tuple(warnings))


def few_tests(settings: Settings, n_tests: int) -> list[str]:
    """Warnings on what ``n_tests`` nominal tests cannot support: the redlines' between-test
    spread (:data:`~workbench.diag.oppoint.MIN_DOF`; with 2 tests the band is widened by the
    quantile of ``MIN_DOF`` degrees of freedom, with 1 it is disabled), and, with one test,
    the leave-one-out check and the between-test spread of the CUSUM references."""
    from scipy.special import stdtrit

    from workbench.diag.oppoint import MIN_DOF

    out = []
    need = MIN_DOF + 1
    if "redline" in settings.diagnosers and n_tests < need:
        secs = ", ".join(settings.table("redline"))
        if n_tests <= 1:
            out.append(
                f"redline/{secs} disabled: {n_tests} nominal test gives no between-test spread "
                f"of the operating-point models; {need} tests needed"
            )
        else:
            alpha = max((b.band_alpha for b in settings.table("redline").values()), default=0.0)
            q = float(stdtrit(MIN_DOF, 1.0 - 0.5 * alpha)) if alpha > 0.0 else math.nan
            q1 = float(stdtrit(n_tests - 1, 1.0 - 0.5 * alpha)) if alpha > 0.0 else math.nan
            out.append(
                f"redline/{secs}: {n_tests} nominal tests give {n_tests - 1} degree(s) of "
                f"freedom for the between-test spread, {need} tests needed for its designed "
                f"false-alarm rate: bands widened to {q:.3g} x the spread (the quantile of "
                f"{MIN_DOF} degrees of freedom; {q1:.3g} on {n_tests - 1}), no designed rate"
            )
    if n_tests == 1:
        out.append(
            "1 nominal test: no leave-one-out false-alarm count and no between-test spread of "
            f"the diagnosers' references; 2 tests needed ({need} for the redlines)"
        )
    return out


def _warning(u: UnitCheck, factor: float, n: int, loo: bool) -> str:
    seen = f"{u.in_sample:.2g} alarm event(s) per firing in sample"
    if loo:
        seen += f", {u.loo:.2g} leave-one-out"
    why = f"{seen} on {n} nominal test(s), above its design of {u.design:.2g}"
    if math.isinf(factor):
        return (
            f"{u.key} disabled: {why}; silencing them needs {WIDEN_MARGIN * u.peak:.3g} x its "
            f"threshold, more than {MAX_WIDEN:g} x"
        )
    what = "band" if u.key.startswith("redline/") else "threshold"
    return f"{u.key} widened: {why}; its {what} x {factor:.3g} (0 events on those firings)"


def _widen(settings: Settings, key: str, factor: float) -> Settings:
    """``settings`` with one unit's threshold or band scaled by ``factor`` (inf: disabled)."""
    name, rest = key.split("/", 1)
    if name == "redline":
        sec, sig = rest.split(".", 1)
        s = settings.get("redline", sec)
        k = sig.lower()
        if math.isinf(factor):
            return settings.with_section("redline", sec, **{f"{k}_band": math.inf})
        changes = {
            f"{k}_band": s.band(sig) * factor,
            f"{k}_between": s.between(sig) * factor,
        }
        return settings.with_section("redline", sec, **changes)
    if name in REGISTRY:
        b = settings.get(name, rest)
        if math.isinf(factor):
            return settings.with_section(name, rest, persist_s=math.inf)
        return settings.with_section(name, rest, lambda_=float(b.lambda_) * factor)
    sensor = settings.sensor
    assert sensor is not None
    r = sensor.relations[key]
    lam = math.inf if math.isinf(factor) else r.lambda_ * factor
    relations: Mapping[str, object] = {**sensor.relations, key: replace(r, lambda_=lam)}
    return settings.with_sensor(replace(sensor, relations=relations))  # type: ignore[arg-type]
