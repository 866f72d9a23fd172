"""Operating-point models of the redlined signals: the nominal value of each branch signal
against the operating point, and the band around it.

The operating point of a sample is ``x = (Pc, MR, P1, T_in)``: the chamber pressure [Pa] and
mixture ratio [-] (``chamber.Pc``, ``chamber.MR``, low-passed with a first-order lag of
``lag_s`` so the prediction follows the water side's thermal lag), the branch inlet pressure
[Pa] (the supply as the branch sees it) and the branch inlet temperature [K]. Each signal has
a linear model around the reference point ``x_ref`` (the mean of the nominal tests)::

    y_hat = y_ref + sum_k b_k (x_k - x_ref_k)          k in REGRESSORS[signal]

fitted by least squares on the nominal tests (block means of ``BLOCK_S``). The band
half-width is ``band_factor`` times the largest out-of-sample residual: each nominal test is
left out in turn, the model refitted on the others and the left-out test's block residuals
measured (leave-one-out), so the band covers what a new firing at another operating point
does, not only the tests it was fitted on. A regressor that only varies between tests (Pc,
MR) needs at least ``3 + its rank`` nominal tests: with fewer, it is left out (and said so).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from workbench.channels import branch_channel
from workbench.record import TestRecord

__all__ = [
    "BETWEEN",
    "BLOCK_S",
    "OP_CHANNELS",
    "REGRESSORS",
    "SignalModel",
    "block_means",
    "fit_signal",
    "lowpass",
    "regressor_series",
]

#: Regressors of each branch signal's nominal value, by priority (kept first when tests are
#: few). P1 and T_in vary within a test (supply drift, inlet drift); Pc and MR mostly between.
REGRESSORS: dict[str, tuple[str, ...]] = {
    "P1": ("Pc", "MR"),
    "P2": ("P1", "Pc", "MR"),
    "Q": ("P1", "Pc", "MR"),
    "T_in": (),
    "T_out": ("T_in", "Pc", "MR"),
    "T_wall": ("T_in", "Pc", "MR"),
}
#: Regressors that vary between tests only (each needs a further nominal test).
BETWEEN = ("Pc", "MR")
#: Combustion-side channel of each combustion regressor.
OP_CHANNELS = {"Pc": "chamber.Pc", "MR": "chamber.MR"}
#: Length of the blocks the fit and the band are computed on [s] (about a trip's persistence).
BLOCK_S = 0.1
#: A regressor that spans less than this share of its reference value (:func:`_spread`) is
#: constant (up to noise) over the nominal tests and left out: its slope cannot be identified.
MIN_SPAN = 0.005
#: Resolution and bound of the start-up transient's end after arming [s].
SETTLE_STEP_S = 0.5
SETTLE_MAX_S = 10.0
#: Added to a start-up transient found on the nominal tests [s].
SETTLE_MARGIN_S = 1.0


def lowpass(
    x: np.ndarray, t: np.ndarray, tau_s: float, y0: float, t0: float = math.nan
) -> tuple[np.ndarray, float, float]:
    """First-order lag ``y += a (x - y)``, ``a = dt / (tau_s + dt)``, from state ``(y0, t0)``
    (``t0`` NaN: the first finite sample starts ``y``); a NaN input holds ``y``. Returns the
    filtered series and the final state. ``tau_s = 0``: ``x`` with NaN holding. The loop is
    compiled (:func:`_lowpass_loop`); :func:`lowpass_step` is the same step for streaming."""
    out = np.empty(x.size, np.float64)
    y, tp = _lowpass_loop(
        np.ascontiguousarray(x, np.float64), np.ascontiguousarray(t, np.float64),
        float(tau_s), float(y0), float(t0), out,
    )  # fmt: skip
    return out, float(y), float(tp)


@njit(cache=True)
def _lowpass_loop(
    x: np.ndarray, t: np.ndarray, tau_s: float, y: float, tp: float, out: np.ndarray
) -> tuple[float, float]:
    """:func:`lowpass_step` over every sample, writing ``out``; returns the final state."""
    for i in range(x.size):
        xi = x[i]
        if not math.isnan(xi):
            if tau_s <= 0.0 or math.isnan(tp):
                y = xi
            else:
                dt = t[i] - tp
                y = y + dt / (tau_s + dt) * (xi - y)
            tp = t[i]
        out[i] = y
    return y, tp


def lowpass_step(y: float, t_prev: float, x: float, t: float, tau_s: float) -> tuple[float, float]:
    """One sample of :func:`lowpass`: returns the new state ``(y, t)``."""
    if math.isnan(x):
        return y, t_prev
    if tau_s <= 0.0 or math.isnan(t_prev):
        return x, t
    dt = t - t_prev
    return y + dt / (tau_s + dt) * (x - y), t


def regressor_series(
    record: TestRecord,
    section: str,
    ref: Mapping[str, float],
    lag_s: float,
    state: list[float] | None = None,
    hold_mr_from_s: float = math.inf,
) -> dict[str, np.ndarray]:
    """Each regressor's samples on ``record`` (SI): Pc and MR low-passed by ``lag_s`` (an
    absent channel reads as its reference value ``ref``), P1 and T_in as measured. ``state``
    (``[y_Pc, y_MR, t_Pc, t_MR]``, updated in place) is the filters' state to continue from.

    From ``hold_mr_from_s`` on (the redlines' arming time) MR is held at its last value: the
    mixture ratio is part of the firing's planned operating point, set before arming, and a
    mixture-ratio change while armed is a failure (L1), not a new operating point. The
    chamber pressure keeps following (throttle steps are planned within a firing)."""
    st = state if state is not None else [math.nan] * 4
    out: dict[str, np.ndarray] = {}
    for j, (name, ch) in enumerate(OP_CHANNELS.items()):
        r0 = float(ref.get(name, math.nan))
        if ch in record:
            x = np.asarray(record[ch], np.float64)
            k = record.n_samples
            if name == "MR" and math.isfinite(hold_mr_from_s):
                k = int(np.searchsorted(record.t, hold_mr_from_s))
            y, st[j], st[2 + j] = lowpass(x[:k], record.t[:k], lag_s, st[j], st[2 + j])
            out[name] = np.concatenate((y, np.full(record.n_samples - k, st[j])))
        else:
            out[name] = np.full(record.n_samples, r0)
    for name in ("P1", "T_in"):
        ch = branch_channel(section, name)
        out[name] = np.asarray(record[ch]) if ch in record else np.full(record.n_samples, np.nan)
    return out


def block_means(x: np.ndarray, n_block: int) -> np.ndarray:
    """Means of consecutive blocks of ``n_block`` samples (NaN ignored; an all-NaN block is
    NaN); the incomplete last block is dropped."""
    m = x.size // max(n_block, 1)
    if m == 0:
        return np.zeros(0)
    b = x[: m * n_block].reshape(m, n_block)
    ok = np.isfinite(b)
    n = ok.sum(axis=1)
    s = np.where(ok, b, 0.0).sum(axis=1)
    return np.where(n > 0, s / np.maximum(n, 1), np.nan)


@dataclass(frozen=True)
class SignalModel:
    """A fitted model of one signal: ``y_hat = ref + sum coef[k] (x_k - x_ref_k)`` and its
    band half-width [signal unit]; ``notes`` say what was left out and why."""

    signal: str
    ref: float
    coef: Mapping[str, float]
    band: float
    notes: tuple[str, ...] = ()
    settle_s: float = 0.0  # after the arming time, the start-up transient's end [s]


def _spread(name: str, parts: Sequence[np.ndarray]) -> float:
    """How much a regressor varies over the nominal tests: for one that varies between tests
    (Pc, MR) the range of the per-test medians (a start-up transient is not a variation);
    otherwise the 5-95 % range of its block means."""
    parts = [p[np.isfinite(p)] for p in parts]
    parts = [p for p in parts if p.size]
    if not parts:
        return 0.0
    if name in BETWEEN:
        return float(np.ptp([np.median(p) for p in parts]))
    v = np.concatenate(parts)
    return float(np.percentile(v, 95.0) - np.percentile(v, 5.0))


def _lstsq(y: np.ndarray, cols: Sequence[np.ndarray]) -> np.ndarray:
    a = np.column_stack([np.ones_like(y), *cols])
    scale = np.maximum(np.abs(a).max(axis=0), 1e-300)
    sol, *_ = np.linalg.lstsq(a / scale, y, rcond=None)
    return np.asarray(sol / scale)


def fit_signal(
    signal: str,
    y: Sequence[np.ndarray],
    x: Sequence[Mapping[str, np.ndarray]],
    x_ref: Mapping[str, float],
    band_factor: float = 2.5,
    t: Sequence[np.ndarray] | None = None,
    floor: float = 0.0,
) -> SignalModel:
    """Fit the model of ``signal`` on per-test block means ``y[i]`` (signal) and ``x[i][k]``
    (regressors), centred on ``x_ref``; the band is ``band_factor`` times the largest
    leave-one-out block residual (in-sample when there is one test) after the start-up
    transient (:func:`settle_time`; ``t[i]`` are the blocks' times since arming [s]), and at
    least ``floor``."""
    n_tests = len(y)
    notes: list[str] = []
    wanted = list(REGRESSORS[signal])
    keep: list[str] = []
    n_between = 0
    for k in wanted:
        spread = _spread(k, [xi[k] for xi in x])
        if spread <= MIN_SPAN * abs(float(x_ref.get(k, 0.0))) or spread == 0.0:
            notes.append(f"{k} left out: constant over the nominal tests")
            continue
        if k in BETWEEN:
            if n_tests < 3 + n_between + 1:
                notes.append(
                    f"{k} left out: {n_tests} nominal test(s), a regressor that varies "
                    f"between tests needs {3 + n_between + 1}"
                )
                continue
            n_between += 1
        keep.append(k)

    def design(idx: Sequence[int]) -> tuple[np.ndarray, list[np.ndarray]]:
        yy = np.concatenate([y[i] for i in idx])
        cols = [np.concatenate([x[i][k] for i in idx]) - x_ref[k] for k in keep]
        ok = np.isfinite(yy)
        for c in cols:
            ok &= np.isfinite(c)
        return yy[ok], [c[ok] for c in cols]

    yy, cols = design(range(n_tests))
    sol = _lstsq(yy, cols) if yy.size > len(keep) else np.r_[np.nanmean(yy), np.zeros(len(keep))]
    res: list[np.ndarray] = []  # |residual| per block, NaN where unusable
    times: list[np.ndarray] = []
    for i in range(n_tests):
        tt = t[i] if t is not None else np.zeros(y[i].size)
        cols_i = [x[i][k] - x_ref[k] for k in keep]
        if n_tests >= 2:
            oy, oc = design([j for j in range(n_tests) if j != i])
            if oy.size <= len(keep):
                continue
            b = _lstsq(oy, oc)
        else:
            b = sol
        r = y[i] - b[0] - sum(bk * c for bk, c in zip(b[1:], cols_i, strict=True))
        res.append(np.abs(r))
        times.append(tt)
    if n_tests < 2:
        notes.append("one nominal test: band from its own spread (not cross-validated)")
    settle, worst = 0.0, 0.0
    if res:
        r_all, t_all = np.concatenate(res), np.concatenate(times)
        ok = np.isfinite(r_all)
        r_all, t_all = r_all[ok], t_all[ok]
        settle = settle_time(r_all, t_all, band_factor, floor)
        after = r_all[t_all >= settle]
        worst = float(after.max()) if after.size else 0.0
    coef = {k: float(b) for k, b in zip(keep, sol[1:], strict=True)}
    band = max(band_factor * worst, floor)
    return SignalModel(signal, float(sol[0]), coef, band, tuple(notes), settle)


def settle_time(r: np.ndarray, t: np.ndarray, band_factor: float, floor: float) -> float:
    """End of the start-up transient [s after arming]: the first multiple of ``SETTLE_STEP_S``
    (at most ``SETTLE_MAX_S``) after which every out-of-sample residual ``r`` (at times ``t``)
    stays within half the band the settled part gives (``band_factor`` times the largest
    residual from ``SETTLE_MAX_S`` on, at least ``floor``), plus ``SETTLE_MARGIN_S`` when
    there was a transient."""
    tail = r[t >= SETTLE_MAX_S]
    if tail.size == 0:
        tail = r
    if tail.size == 0:
        return 0.0
    half = 0.5 * max(band_factor * float(tail.max()), floor)
    settle = 0.0
    while settle < SETTLE_MAX_S:
        rest = r[t >= settle]
        if rest.size == 0 or float(rest.max()) <= half:
            break
        settle += SETTLE_STEP_S
    # a new firing's start-up differs from the nominal ones': a margin once there was one
    return min(settle + SETTLE_MARGIN_S, SETTLE_MAX_S) if settle > 0.0 else 0.0
