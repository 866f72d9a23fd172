"""Calibration of every diagnoser setting from nominal tests (paper VI: "identified on a
nominal firing interval").

On the armed steady-state interval of each nominal test and for each branch:

1. sensor noise sigmas from first differences of each channel's fresh samples (held samples
   of a multi-rate export left out; robust: 1.4826 MAD / sqrt 2); a channel with
   no valid sample or a zero estimate (constant, stuck) is an error naming it;
2. each diagnoser's own hook (:meth:`~workbench.diag.base.Diagnoser.calibrate`): ``c0`` by
   closed-form least squares of ``y = h c`` (``c_ref = c0`` unless the campaign's
   ``[reference.<section>] c0`` gives one a priori); ``d0 = b c0`` with ``b = a^2 / V2``;
   ``H0`` by least squares of the steady thermal balance ``a (T_in - T2) + H (T_wall - T2) = 0``;
3. redline bands: operating-point models and prediction intervals
   (:func:`workbench.diag.redlines.calibrate_bands`);
4. the diagnosers are run with these settings; on each residual ``mu0`` (mean), ``sigma``
   (std; for PI the std of the instantaneous c, the noise of the identified quantity),
   ``sigma_lr`` (long-run std, autocorrelation included) and ``mu0_se`` (uncertainty of mu0
   on a new test) are measured; ``delta = delta_sigma * sigma`` and ``lambda`` is the
   smallest (>= 2) whose expected false alarms per firing (Siegmund's ARL on ``sigma_lr``,
   mu0 off by 3 ``mu0_se``) meet the target.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.channels import BRANCH_SIGNALS, SECTIONS, branch_channel
from workbench.diag.base import NominalBranch, Status
from workbench.diag.cusum import long_run_sigma
from workbench.diag.registry import REGISTRY, cusum_names
from workbench.diag.run import run_diagnosers
from workbench.diag.settings import Settings, check_settings, default_settings
from workbench.diag.settings_base import POSITIVE
from workbench.errors import WorkbenchError
from workbench.rates import channel_rate
from workbench.record import TestRecord

if TYPE_CHECKING:
    from workbench.campaign import Campaign
    from workbench.diag.guard import Guarded

__all__ = [
    "calibrate",
    "calibrate_campaign",
    "calibrate_guarded",
    "calibrate_on_nominal",
    "calibration_report",
    "noise_sigma",
    "fresh_noise_sigma",
]

#: ``[reference.<section>]`` keys calibration reads; each must be a positive finite number.
REFERENCE_KEYS = ("c0", "wave_speed_m_s", "volume2_m3", "density_kg_m3")


def noise_sigma(x: np.ndarray) -> float:
    """White-noise std estimated from first differences, robust to steps: 1.4826 MAD / sqrt 2."""
    return _mad_sigma(np.diff(x[np.isfinite(x)]))


def _mad_sigma(d: np.ndarray) -> float:
    if d.size < 4:
        return float("nan")
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def fresh_noise_sigma(windows: Sequence[TestRecord], channel: str) -> float:
    """White-noise std of one channel over several tests, from the first differences of its
    **fresh** samples only (:mod:`workbench.rates`: a channel held on a faster grid repeats
    each acquisition; its differences over held samples are zero and say nothing about the
    noise). Differences never span two tests."""
    diffs = [np.diff(w[channel][channel_rate(w, channel).fresh]) for w in windows if channel in w]
    return _mad_sigma(np.concatenate(diffs) if diffs else np.zeros(0))


def _window(rec: TestRecord, settings: Settings) -> TestRecord:
    g = settings.general.for_record(float(rec.t[-1]))
    return rec.slice_time(g.start_s, g.stop_s)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def _tests(ids: Sequence[str]) -> str:
    return f"nominal test(s) {', '.join(ids)}" if ids else "the nominal tests"


def _check_reference(reference: Mapping[str, Mapping[str, float]]) -> None:
    for sec, ref in reference.items():
        for key in REFERENCE_KEYS:
            if key in ref:
                problem = POSITIVE.problem(float(ref[key]))
                if problem:
                    raise WorkbenchError(None, f"[reference.{sec}] {key}: {problem}")


def _noise(
    sec: str, windows: Sequence[TestRecord], names: Iterable[str], ids: Sequence[str]
) -> dict[str, float]:
    """Each signal's noise sigma on its fresh samples; an unusable one (no valid samples, or
    a zero or non-finite estimate: a constant or stuck channel) is an error naming the channel
    and the tests."""
    sig = {}
    for name in names:
        channel = branch_channel(sec, name)
        sigma = fresh_noise_sigma(windows, channel)
        if not math.isfinite(sigma):
            raise WorkbenchError(
                None, f"{channel}: no valid samples in the armed window of {_tests(ids)}"
            )
        if sigma <= 0.0:
            raise WorkbenchError(
                None,
                f"{channel}: zero noise estimate on {_tests(ids)} (a constant or stuck "
                "channel cannot calibrate a diagnoser)",
            )
        sig[name] = sigma
    return sig


def calibrate(
    records: Iterable[TestRecord],
    base: Settings | None = None,
    reference: Mapping[str, Mapping[str, float]] | None = None,
    delta_sigma: float = 1.0,
    redline_options: Mapping[str, float] | None = None,
) -> Settings:
    """Settings identified on nominal tests, for the diagnosers ``base`` enables (default:
    the default set), each by its :meth:`~workbench.diag.base.Diagnoser.calibrate` hook.

    ``reference`` is a campaign's ``[reference.<section>]`` tables (geometry, a priori ``c0``);
    ``redline_options`` are the redlines' calibration options (``redline_false_alarm``,
    ``redline_min_time_s``, ``redline_lag_s``: :func:`workbench.diag.redlines.calibrate_bands`).
    Never returns
    settings that :func:`~workbench.diag.settings.load_settings` would refuse: an unusable
    channel or value is a :class:`WorkbenchError` naming the channel or key and the tests.
    """
    recs = [r for r in records if r.n_samples > 1]
    if not recs:
        raise WorkbenchError(None, "calibration needs at least one nominal test with samples")
    ids = [r.meta.test_id for r in recs if r.meta.test_id]
    rate = float(np.median([r.sample_rate_hz for r in recs]))
    s = base if base is not None else default_settings(rate)
    # a base's [sensor] tables were calibrated on other tests (workbench calibrate redoes them)
    s = s.with_general(rate_hz=rate).with_sensor(None)
    check_settings(s, why=" (calibration base)")
    reference = reference or {}
    _check_reference(reference)
    windows = [_window(r, s) for r in recs]
    if all(w.n_samples < 10 for w in windows):
        raise WorkbenchError(
            None,
            f"{_tests(ids)}: no samples after start_s = {s.general.start_s} s (steady state)",
        )
    options = dict(redline_options or {})
    for sec in SECTIONS:
        chans = {sig: branch_channel(sec, sig) for sig in BRANCH_SIGNALS}
        if not all(c in windows[0] for c in chans.values()):
            continue
        data = {sig: _cat([w[c] for w in windows if c in w]) for sig, c in chans.items()}
        nominal = NominalBranch(
            section=sec,
            data=data,
            sigma=_noise(sec, windows, data, ids),
            reference=reference.get(sec, {}),
            windows=windows,
            test_ids=tuple(ids),
            options=options,
        )
        for name in s.diagnosers:
            s = _replace_block(s, name, sec, REGISTRY[name].calibrate(s.get(name, sec), nominal))
    s = _calibrate_residuals(s, recs, windows, delta_sigma)
    s = s.with_designed_lambda()
    check_settings(s, why=f" (calibrated on {_tests(ids)})")
    return s


def _replace_block(s: Settings, name: str, sec: str, block: Any) -> Settings:
    return s.with_section(name, sec, **{f.name: getattr(block, f.name) for f in fields(block)})


def _calibrate_residuals(
    s: Settings, recs: list[TestRecord], windows: Sequence[TestRecord], delta_sigma: float
) -> Settings:
    residuals: dict[tuple[str, str], list[np.ndarray]] = {}
    refs: dict[tuple[str, str], list[float]] = {}
    for rec in recs:
        for tr in run_diagnosers(rec, s, diagnosers=cusum_names(s.diagnosers)):
            # monitoring samples only: the residual against the test's own reference
            r = tr.residual[(tr.status == Status.OK) & np.isfinite(tr.residual)]
            if r.size > 10:
                residuals.setdefault((tr.diagnoser, tr.section), []).append(r)
            ref = float(tr.info.get("reference", math.nan))
            if math.isfinite(ref):
                refs.setdefault((tr.diagnoser, tr.section), []).append(ref)
    s = _calibrate_references(s, refs)
    for (name, sec), parts in residuals.items():
        cls = REGISTRY[name]
        r = _cat(parts)
        cur = s.get(name, sec)
        max_lag = cls.long_run_lag(cur, s.general.rate_hz)
        slr = max(long_run_sigma(p, max_lag) for p in parts)
        sig = cls.residual_noise(cur, sec, r, windows)
        for key, value in (("sigma", sig), ("sigma_lr", slr)):
            if not (math.isfinite(value) and value > 0.0):
                raise WorkbenchError(
                    None,
                    f"{name}/{sec}: residual {key} = {value:g} on the nominal tests (the "
                    f"channels {', '.join(cls.signals)} of {sec} carry no usable noise)",
                )
        # uncertainty of mu0 on a new test: spread of the per-test means (when there are
        # several tests) plus the standard error of the pooled mean
        means = np.array([p.mean() for p in parts])
        between = float(np.var(means, ddof=1)) if means.size > 1 else 0.0
        mu0_se = math.sqrt(between + slr**2 / r.size)
        s = s.with_section(
            name,
            sec,
            mu0=float(np.mean(r)),
            sigma=sig,
            sigma_lr=slr,
            delta=delta_sigma * sig,
            mu0_se=mu0_se,
        )
    return s


#: Smallest relative spread of the per-test references written (a single nominal test, or
#: references identical to the digit, would otherwise give a zero spread).
MIN_REF_SPREAD = 1e-3


def _calibrate_references(s: Settings, refs: Mapping[tuple[str, str], list[float]]) -> Settings:
    """The archive's nominal reference (the mean of the per-test references identified on the
    nominal tests) and its relative spread (their std, ``MIN_REF_SPREAD`` at least), for the
    between-test check of each diagnoser that identifies its own reference."""
    for (name, sec), values in refs.items():
        field = getattr(REGISTRY[name], "reference_field", None)
        if field is None or not values:
            continue
        v = np.asarray(values)
        mean = float(np.mean(v))
        spread = float(np.std(v, ddof=1)) / abs(mean) if v.size > 1 and mean else 0.0
        s = s.with_section(
            name,
            sec,
            **{field: mean, "ref_spread": max(spread, MIN_REF_SPREAD), "ref_tests": float(v.size)},
        )
    return s


def calibration_report(records: Iterable[TestRecord], settings: Settings) -> list[dict[str, Any]]:
    """Per diagnoser and branch on the given (nominal) tests: expected false alarms per firing
    (the design figure) beside the alarms observed (rising edges of the flag) and the flagged
    share of the armed time."""

    rows: dict[str, dict[str, Any]] = {}
    for rec in records:
        for tr in run_diagnosers(rec, settings):
            row = rows.setdefault(
                tr.key,
                {"key": tr.key, "tests": 0, "expected": 0.0, "observed": 0, "flagged_share": 0.0},
            )
            row["tests"] += 1
            row["expected"] += float(tr.info.get("expected_false_alarms", float("nan")))
            f = tr.flag.astype(np.int8)
            row["observed"] += int(np.count_nonzero(np.diff(f, prepend=0) == 1))
            armed = tr.status != Status.WARMUP
            row["flagged_share"] += float(np.mean(tr.flag[armed])) if armed.any() else 0.0
    out = []
    for row in rows.values():
        n = row["tests"]
        out.append(
            {
                **row,
                "expected": row["expected"] / n,
                "observed": row["observed"] / n,
                "flagged_share": row["flagged_share"] / n,
            }
        )
    from workbench.diag.capability import add_design

    return add_design(out, settings)  # lambda, delta and the lambda-bound warning per residual


def calibrate_guarded(
    records: Sequence[TestRecord],
    sensors: bool = True,
    loo: bool = True,
    **options: Any,
) -> Guarded:
    """:func:`calibrate` (options as there), the sensor checks' ``[sensor]`` tables with
    ``sensors``, then the guard (:func:`workbench.diag.guard.guard`): every unit run on the
    tests calibrated on and, with ``loo`` and two tests or more, on each test left out of a
    calibration on the others; what false-alarms is widened or disabled, with a warning."""
    from workbench.diag.guard import guard

    def raw(recs: Sequence[TestRecord]) -> Settings:
        s = calibrate(recs, **options)
        if sensors:
            from workbench.diag.sensor.calibrate import calibrate_sensors

            s = s.with_sensor(calibrate_sensors(recs, s))
        return s

    return guard(raw(records), records, raw if loo else None)


def calibrate_on_nominal(campaign: Campaign, **options: Any) -> tuple[Settings, list[str]]:
    """Settings for a campaign's tests: calibrated on its nominal tests (``nominal = true``)
    with its ``[reference.<section>]`` tables, or the uncalibrated defaults when it has no
    nominal test. Returns the settings and the ids of the tests used (empty: defaults).

    The one place where ``replay``, ``diagnose``, ``check`` and ``sweep`` get their settings
    when no settings file is given. The guard runs in sample (the diagnosers once more on
    each nominal test; the leave-one-out calibrations are ``workbench calibrate``'s): a unit
    that alarms on a test it was calibrated on is widened or disabled, and stderr says so."""
    import sys

    ids = [e.id for e in campaign.entries if e.nominal is True]
    if not ids:
        return options.get("base") or default_settings(), []
    records = [campaign.load(i) for i in ids]
    out = calibrate_guarded(
        records, sensors=False, loo=False, reference=campaign.info.reference, **options
    )
    for w in out.warnings:
        print(f"calibration on {len(ids)} nominal test(s) of {campaign.name}: warning: {w}",
              file=sys.stderr)  # fmt: skip
    return out.settings, ids


def calibrate_campaign(folder: str | Path, **options: Any) -> tuple[Settings, list[str]]:
    """Settings calibrated on a campaign folder's nominal tests (see
    :func:`calibrate_on_nominal`); a campaign without a nominal test is an error."""
    from workbench.campaign import open_campaign

    settings, ids = calibrate_on_nominal(open_campaign(folder), **options)
    if not ids:
        raise WorkbenchError(Path(folder), "no test marked nominal = true to calibrate on")
    return settings, ids
