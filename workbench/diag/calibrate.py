"""Calibration of every diagnoser setting from nominal tests (paper VI: "identified on a
nominal firing interval").

On the armed steady-state interval of each nominal test and for each branch:

1. sensor noise sigmas from first differences (robust: 1.4826 MAD / sqrt 2);
2. ``c0`` by closed-form least squares of ``y = h c`` (``c_ref = c0`` unless the campaign's
   ``[reference.<section>] c0`` gives one a priori); ``d0 = b c0`` with ``b = a^2 / V2``;
   ``H0`` by least squares of the steady thermal balance ``a (T_in - T2) + H (T_wall - T2) = 0``;
3. redline bands: nominal min/max widened by a margin;
4. the diagnosers are run with these settings; on each residual ``mu0`` (mean), ``sigma``
   (std; for PI the std of the instantaneous c, the noise of the identified quantity),
   ``sigma_lr`` (long-run std, autocorrelation included) and ``mu0_se`` (uncertainty of mu0
   on a new test) are measured; ``delta = delta_sigma * sigma`` and ``lambda`` is the
   smallest (>= 2) whose expected false alarms per firing (Siegmund's ARL on ``sigma_lr``,
   mu0 off by 3 ``mu0_se``) meet the target.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.channels import SECTIONS, branch_channel
from workbench.diag.cusum import long_run_sigma
from workbench.diag.settings import (
    NOMINAL_VOLUME2_M3,
    NOMINAL_WAVE_SPEED_M_S,
    WATER_DENSITY_KG_M3,
    Settings,
    default_settings,
)
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

if TYPE_CHECKING:
    from workbench.campaign import Campaign

__all__ = [
    "calibrate",
    "calibrate_campaign",
    "calibrate_on_nominal",
    "calibration_report",
    "noise_sigma",
]

_TEMPERATURES = ("T_in", "T_out", "T_wall")


def noise_sigma(x: np.ndarray) -> float:
    """White-noise std estimated from first differences, robust to steps: 1.4826 MAD / sqrt 2."""
    d = np.diff(x[np.isfinite(x)])
    if d.size < 4:
        return float("nan")
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def _window(rec: TestRecord, settings: Settings) -> TestRecord:
    g = settings.general.for_record(float(rec.t[-1]))
    return rec.slice_time(g.start_s, g.stop_s)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def calibrate(
    records: Iterable[TestRecord],
    base: Settings | None = None,
    reference: Mapping[str, Mapping[str, float]] | None = None,
    delta_sigma: float = 1.0,
    redline_margin: float = 0.05,
    redline_margin_k: float = 10.0,
) -> Settings:
    """Settings identified on nominal tests.

    ``reference`` is a campaign's ``[reference.<section>]`` tables (geometry, a priori ``c0``);
    ``redline_margin`` widens the pressure and flow bands by that fraction of the nominal
    mean, ``redline_margin_k`` the temperature bands by that many kelvin.
    """
    recs = [r for r in records if r.n_samples > 1]
    if not recs:
        raise WorkbenchError(None, "calibration needs at least one nominal test with samples")
    rate = float(np.median([r.sample_rate_hz for r in recs]))
    s = base if base is not None else default_settings(rate)
    s = s.with_general(rate_hz=rate)
    reference = reference or {}
    windows = [_window(r, s) for r in recs]
    if all(w.n_samples < 10 for w in windows):
        raise WorkbenchError(
            None,
            f"no nominal test has samples after start_s = {s.general.start_s} s (steady state)",
        )
    for sec in SECTIONS:
        chans = {sig: branch_channel(sec, sig) for sig in ("P1", "P2", "Q", *_TEMPERATURES)}
        if not all(c in windows[0] for c in chans.values()):
            continue
        data = {sig: _cat([w[c] for w in windows if c in w]) for sig, c in chans.items()}
        s = _calibrate_models(s, sec, data, reference.get(sec, {}))
        s = _calibrate_redlines(s, sec, data, redline_margin, redline_margin_k)
    s = _calibrate_residuals(s, recs, delta_sigma)
    return s.with_designed_lambda()


def _calibrate_models(
    s: Settings, sec: str, x: Mapping[str, np.ndarray], ref: Mapping[str, float]
) -> Settings:
    sig = {k: noise_sigma(v) for k, v in x.items()}
    ok = np.isfinite(x["Q"]) & np.isfinite(x["P1"]) & np.isfinite(x["P2"]) & (x["P1"] > x["P2"])
    q, dp = x["Q"][ok], (x["P1"] - x["P2"])[ok]
    h = np.maximum(q, 0.0) ** 0.125 * np.sqrt(dp)
    c_ls = float(np.dot(h, q) / np.dot(h, h))  # closed-form LS of y = h c
    c_ref = float(ref.get("c0", c_ls))
    s = s.with_section("PI", sec, c0=c_ref, c_ref=c_ref, v0=(0.01 * c_ref) ** 2, sigma_y=sig["Q"])
    kfp = s.get("KF-P", sec)
    b = kfp.b
    if "wave_speed_m_s" in ref or "volume2_m3" in ref:
        a_m_s = ref.get("wave_speed_m_s", NOMINAL_WAVE_SPEED_M_S)
        b = a_m_s**2 / ref.get("volume2_m3", NOMINAL_VOLUME2_M3)
    d0 = b * c_ls
    s = s.with_section(
        "KF-P",
        sec,
        b=b,
        d0=d0,
        var_d0=(0.01 * d0) ** 2,
        sigma_q=sig["Q"],
        sigma_p1=sig["P1"],
        sigma_p2=sig["P2"],
    )
    kft = s.get("KF-T", sec)
    rho_v = kft.rho_v2_kg
    if "volume2_m3" in ref or "density_kg_m3" in ref:
        rho_v = ref.get("density_kg_m3", WATER_DENSITY_KG_M3) * ref.get(
            "volume2_m3", NOMINAL_VOLUME2_M3
        )
    okt = ok & np.isfinite(x["T_in"]) & np.isfinite(x["T_out"]) & np.isfinite(x["T_wall"])
    a = np.maximum(x["Q"][okt], 0.0) / rho_v
    dw = x["T_wall"][okt] - x["T_out"][okt]
    di = x["T_in"][okt] - x["T_out"][okt]
    h0 = float(-np.dot(a * di, dw) / np.dot(dw, dw)) if np.dot(dw, dw) > 0 else kft.h0
    h0 = max(h0, 1e-6)
    s = s.with_section(
        "KF-T",
        sec,
        rho_v2_kg=rho_v,
        h0=h0,
        var_h0=(0.05 * h0) ** 2,
        sigma_q=sig["Q"],
        sigma_t_in=sig["T_in"],
        sigma_t_wall=sig["T_wall"],
        sigma_t_out=sig["T_out"],
    )
    return s


def _calibrate_redlines(
    s: Settings, sec: str, x: Mapping[str, np.ndarray], margin: float, margin_k: float
) -> Settings:
    changes: dict[str, float] = {}
    for sig, v in x.items():
        v = v[np.isfinite(v)]
        if v.size == 0:
            continue
        m = margin_k if sig in _TEMPERATURES else margin * abs(float(np.mean(v)))
        changes[f"{sig.lower()}_min"] = float(np.min(v)) - m
        changes[f"{sig.lower()}_max"] = float(np.max(v)) + m
    return s.with_section("redline", sec, **changes)


def _instant_c(rec: TestRecord, sec: str, s: Settings) -> np.ndarray:
    """The instantaneous c = q^0.875 / sqrt(P1 - P2) on the armed window (PI's noise)."""
    w = _window(rec, s)
    q, p1, p2 = (w[branch_channel(sec, x)] for x in ("Q", "P1", "P2"))
    ok = np.isfinite(q) & np.isfinite(p1) & np.isfinite(p2) & (p1 > p2) & (q > 0)
    return np.asarray(q[ok] ** 0.875 / np.sqrt((p1 - p2)[ok]))


def _calibrate_residuals(s: Settings, recs: list[TestRecord], delta_sigma: float) -> Settings:
    from workbench.diag.run import run_diagnosers

    residuals: dict[tuple[str, str], list[np.ndarray]] = {}
    for rec in recs:
        for tr in run_diagnosers(rec, s, diagnosers=("PI", "KF-P", "KF-T")):
            r = tr.residual[(tr.status == 0) & np.isfinite(tr.residual)]
            if r.size > 10:
                residuals.setdefault((tr.diagnoser, tr.section), []).append(r)
    for (name, sec), parts in residuals.items():
        r = _cat(parts)
        cur = s.get(name, sec)
        max_lag = None
        if name == "PI":  # an exponential memory: correlation over several memory times
            max_lag = int(5 * cur.memory_s * s.general.rate_hz)
        slr = max(long_run_sigma(p, max_lag) for p in parts)
        if name == "PI":
            sig = float(np.std(_cat([_instant_c(rec, sec, s) for rec in recs])))
        else:
            sig = float(np.std(r))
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


def calibration_report(records: Iterable[TestRecord], settings: Settings) -> list[dict[str, Any]]:
    """Per diagnoser and branch on the given (nominal) tests: expected false alarms per firing
    (the design figure) beside the alarms observed (rising edges of the flag) and the flagged
    share of the armed time."""
    from workbench.diag.run import run_diagnosers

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
            armed = tr.status != 3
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
    return out


def calibrate_on_nominal(campaign: Campaign, **options: Any) -> tuple[Settings, list[str]]:
    """Settings for a campaign's tests: calibrated on its nominal tests (``nominal = true``)
    with its ``[reference.<section>]`` tables, or the uncalibrated defaults when it has no
    nominal test. Returns the settings and the ids of the tests used (empty: defaults).

    The one place where ``replay``, ``diagnose``, ``check`` and ``sweep`` get their settings
    when no settings file is given."""
    ids = [e.id for e in campaign.entries if e.nominal is True]
    if not ids:
        return options.get("base") or default_settings(), []
    records = [campaign.load(i) for i in ids]
    return calibrate(records, reference=campaign.info.reference, **options), ids


def calibrate_campaign(folder: str | Path, **options: Any) -> tuple[Settings, list[str]]:
    """Settings calibrated on a campaign folder's nominal tests (see
    :func:`calibrate_on_nominal`); a campaign without a nominal test is an error."""
    from workbench.campaign import open_campaign

    settings, ids = calibrate_on_nominal(open_campaign(folder), **options)
    if not ids:
        raise WorkbenchError(Path(folder), "no test marked nominal = true to calibrate on")
    return settings, ids
