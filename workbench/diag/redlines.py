"""Redlines: today's bench practice, the baseline every model-based diagnoser is compared with,
made to follow the operating point.

Each water channel of a branch has an operating-point band: its nominal value ``y_hat`` is a
linear model of the operating point (Pc, MR, the branch's P1 and T_in; see
:mod:`workbench.diag.oppoint`) and the channel is outside when ``|y - y_hat| > band``. It also
has absolute limits ``[min, max]`` [SI] (open unless set). A channel trips when it stays
outside for at least ``min_time_s``. The branch flag is raised while any channel is tripped;
each channel's trip is kept in ``Trace.extra["trip.<signal>"]``. Armed in the same window as
the other diagnosers (start-up and shutdown cross every steady-state band). A test whose
operating point leaves the calibrated range says so in ``Trace.info["operating_point"]``.
"""

from __future__ import annotations

import math
from collections.abc import Container, Mapping
from dataclasses import dataclass, fields, replace
from typing import ClassVar, NamedTuple

import numpy as np

from workbench.channels import BRANCH_SIGNALS, branch_channel
from workbench.diag import kernels as k
from workbench.diag import oppoint as op
from workbench.diag.base import Diagnoser, NominalBranch, Step, Trace
from workbench.diag.engine import armed_seconds, make_step
from workbench.diag.settings_base import General, Range, num
from workbench.record import TestRecord

__all__ = ["Redline", "RedlineSettings", "TEMPERATURES", "OP_RANGE"]

_BAND = Range(inf=True)
_HALF = Range(lo=0.0, lo_open=True, inf=True)
_LAG = Range(lo=0.0, hi=60.0)
#: Branch signals whose bands are widened by kelvins (the others by a share of the mean).
TEMPERATURES = ("T_in", "T_out", "T_wall")
#: Operating-point quantities whose calibrated range is kept: key prefix -> regressor.
OP_RANGE = {"pc": "Pc", "mr": "MR", "p1": "P1", "t_in": "T_in"}
#: Smallest band half-width, in sensor noise sigmas (single samples are compared with it).
NOISE_FLOOR = 4.0
_DISPLAY = {"Pc": (1e-5, "bar"), "MR": (1.0, ""), "P1": (1e-5, "bar"), "T_in": (1.0, "K")}


@dataclass(frozen=True)
class RedlineSettings:
    """Redlines of one branch [SI]: per channel an operating-point band (``<s>_ref`` at the
    reference point, slopes ``<s>_per_<x>``, half-width ``<s>_band``; inf: no band) and
    absolute limits ``<s>_min``/``<s>_max``; trip after ``min_time_s``. ``pc_ref``,
    ``mr_ref`` are the reference operating point (``p1_ref``, ``t_in_ref`` those of P1 and
    T_in), ``<x>_lo``/``<x>_hi`` the calibrated range, ``lag_s`` the lag applied to Pc, MR."""

    ORDERED: ClassVar[tuple[tuple[str, str, str], ...]] = tuple(
        (f"{s.lower()}_min", f"{s.lower()}_max", "<=") for s in BRANCH_SIGNALS
    ) + tuple((f"{x}_lo", f"{x}_hi", "<=") for x in OP_RANGE)

    min_time_s: float = num(0.1, Range(lo=0.0, inf=True))  # [s]; inf: never trips
    p1_min: float = num(-math.inf, _BAND)
    p1_max: float = num(math.inf, _BAND)
    p2_min: float = num(-math.inf, _BAND)
    p2_max: float = num(math.inf, _BAND)
    q_min: float = num(-math.inf, _BAND)
    q_max: float = num(math.inf, _BAND)
    t_in_min: float = num(-math.inf, _BAND)
    t_in_max: float = num(math.inf, _BAND)
    t_out_min: float = num(-math.inf, _BAND)
    t_out_max: float = num(math.inf, _BAND)
    t_wall_min: float = num(-math.inf, _BAND)
    t_wall_max: float = num(math.inf, _BAND)
    # operating-point bands: nominal value at the reference point [signal unit], half-width
    p1_ref: float = num(0.0)
    p1_band: float = num(math.inf, _HALF)
    p2_ref: float = num(0.0)
    p2_band: float = num(math.inf, _HALF)
    q_ref: float = num(0.0)
    q_band: float = num(math.inf, _HALF)
    t_in_ref: float = num(0.0)
    t_in_band: float = num(math.inf, _HALF)
    t_out_ref: float = num(0.0)
    t_out_band: float = num(math.inf, _HALF)
    t_wall_ref: float = num(0.0)
    t_wall_band: float = num(math.inf, _HALF)
    # slopes [signal unit per regressor unit]
    p1_per_pc: float = num(0.0)
    p1_per_mr: float = num(0.0)
    p2_per_p1: float = num(0.0)
    p2_per_pc: float = num(0.0)
    p2_per_mr: float = num(0.0)
    q_per_p1: float = num(0.0)
    q_per_pc: float = num(0.0)
    q_per_mr: float = num(0.0)
    t_out_per_t_in: float = num(0.0)
    t_out_per_pc: float = num(0.0)
    t_out_per_mr: float = num(0.0)
    t_wall_per_t_in: float = num(0.0)
    t_wall_per_pc: float = num(0.0)
    t_wall_per_mr: float = num(0.0)
    # reference operating point and calibrated range [Pa, -, Pa, K]
    pc_ref: float = num(0.0)
    mr_ref: float = num(0.0)
    pc_lo: float = num(-math.inf, _BAND)
    pc_hi: float = num(math.inf, _BAND)
    mr_lo: float = num(-math.inf, _BAND)
    mr_hi: float = num(math.inf, _BAND)
    p1_lo: float = num(-math.inf, _BAND)
    p1_hi: float = num(math.inf, _BAND)
    t_in_lo: float = num(-math.inf, _BAND)
    t_in_hi: float = num(math.inf, _BAND)
    lag_s: float = num(0.0, _LAG)  # [s] first-order lag of Pc and MR in the models
    settle_s: float = num(0.0, Range(lo=0.0, hi=60.0))  # [s] armed this long after start_s

    def limits(self, signal: str) -> tuple[float, float]:
        """(min, max) of branch signal ``signal`` (``"P1"``, ``"T_out"``, ...)."""
        key = signal.lower()
        return getattr(self, f"{key}_min"), getattr(self, f"{key}_max")

    def band(self, signal: str) -> float:
        """Half-width of the operating-point band of ``signal`` (inf: none)."""
        return float(getattr(self, f"{signal.lower()}_band"))

    def slope(self, signal: str, regressor: str) -> float:
        """``d y_hat / d x`` of ``signal`` on ``regressor`` (0 when not a regressor)."""
        key = f"{signal.lower()}_per_{regressor.lower()}"
        return float(getattr(self, key, 0.0))

    def reference(self) -> dict[str, float]:
        """The reference operating point (regressor -> value)."""
        return {"Pc": self.pc_ref, "MR": self.mr_ref, "P1": self.p1_ref, "T_in": self.t_in_ref}

    def predict(self, signal: str, x: Mapping[str, np.ndarray | float]) -> np.ndarray | float:
        """Nominal value of ``signal`` at operating point ``x`` (regressor -> value(s))."""
        ref = self.reference()
        y: np.ndarray | float = float(getattr(self, f"{signal.lower()}_ref"))
        for r in op.REGRESSORS[signal]:
            b = self.slope(signal, r)
            if b != 0.0:
                y = y + b * (x[r] - ref[r])
        return y


def _z(s: RedlineSettings, signal: str, v: np.ndarray, x: Mapping[str, np.ndarray]) -> np.ndarray:
    """Normalised deviation of ``signal``: ``(v - y_hat) / band`` (0 without a band or where the
    operating point is unknown), +-inf outside the absolute limits, NaN where ``v`` is NaN. A
    channel is outside when ``|z| > 1``."""
    lo, hi = s.limits(signal)
    band = s.band(signal)
    if math.isinf(band):
        z = np.zeros_like(v)
    else:
        z = (v - np.asarray(s.predict(signal, x), np.float64)) / band
        z = np.where(np.isfinite(z), z, 0.0)
    z = np.where(v < lo, -np.inf, np.where(v > hi, np.inf, z))
    return np.where(np.isnan(v), np.nan, z)


class _Line(NamedTuple):
    """One signal's redline on the streaming path: absolute limits, band half-width, nominal
    value at the reference and ``(regressor, slope, reference)`` terms, read once from the
    settings (the same terms, in the same order, as :meth:`RedlineSettings.predict`)."""

    lo: float
    hi: float
    band: float
    y0: float
    terms: tuple[tuple[str, float, float], ...]


def _line(s: RedlineSettings, signal: str) -> _Line:
    ref = s.reference()
    terms = tuple(
        (r, s.slope(signal, r), ref[r]) for r in op.REGRESSORS[signal] if s.slope(signal, r) != 0.0
    )
    lo, hi = s.limits(signal)
    return _Line(lo, hi, s.band(signal), float(getattr(s, f"{signal.lower()}_ref")), terms)


#: MR is held this many lags ``lag_s`` after the redlines arm (see ``regressor_series``).
MR_HOLD_LAGS = 3.0


def _z_one(line: _Line, v: float, x: Mapping[str, float]) -> float:
    """:func:`_z` of one sample (the streaming path; same arithmetic on Python floats)."""
    if math.isnan(v):
        return math.nan
    if v < line.lo:
        return -math.inf
    if v > line.hi:
        return math.inf
    if math.isinf(line.band) or line.band == 0.0:
        return 0.0
    y = line.y0
    for r, b, r0 in line.terms:
        y = y + b * (x[r] - r0)
    z = (v - y) / line.band
    return z if math.isfinite(z) else 0.0


def _fmt(name: str, value: float) -> str:
    scale, unit = _DISPLAY[name]
    return f"{name} {value * scale:.4g}{(' ' + unit) if unit else ''}"


class Redline(Diagnoser[RedlineSettings]):
    name: ClassVar[str] = "redline"
    signals: ClassVar[tuple[str, ...]] = tuple(BRANCH_SIGNALS)
    sees = frozenset({"L1", "L2", "L3"})
    settings_type = RedlineSettings
    has_cusum = False

    def __init__(
        self, section: str, settings: RedlineSettings, general: General | None = None
    ) -> None:
        super().__init__(section, settings, general)
        g = self.general
        self._prm = np.array([settings.min_time_s, g.start_s + settings.settle_s, g.stop_s])
        self._lo = np.full(len(self.signals), -1.0)
        self._hi = np.full(len(self.signals), 1.0)
        self._state = np.zeros(1 + len(self.signals))
        self._values = np.zeros(len(self.signals))
        self._trips = np.zeros(len(self.signals))
        self._trip_names = tuple(f"trip.{s}" for s in self.signals)
        self._ref = settings.reference()
        self._lag = [0.0, 0.0, math.nan, math.nan]  # filtered Pc, MR; their last times
        self._lines = tuple(_line(settings, sig) for sig in self.signals)
        # MR is held from arming plus three lags (its low-pass has settled to 95 %) on
        self._mr_hold_s = float(self._prm[1]) + MR_HOLD_LAGS * settings.lag_s
        self.reset()

    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> RedlineSettings:
        """No band: nothing trips until calibrated or set."""
        return RedlineSettings()

    @classmethod
    def calibrate(cls, current: RedlineSettings, nominal: NominalBranch) -> RedlineSettings:
        """Operating-point bands fitted on the nominal tests (:func:`calibrate_bands`)."""
        return calibrate_bands(current, nominal)[0]

    @classmethod
    def lacking(cls, section: str, present: Container[str]) -> tuple[str, ...]:
        """Redlines run on whatever of their channels are present: they lack something only
        when every channel is absent."""
        absent = super().lacking(section, present)
        return absent if len(absent) == len(cls.signals) else ()

    def reset(self) -> None:
        self._state[:] = 0.0
        self._state[0] = np.nan
        self._lag[:] = [math.nan] * 4

    def update(self, t_s: float, sample: Mapping[str, float]) -> Step:
        nan = float("nan")
        tau = self.settings.lag_s
        for j, (name, ch) in enumerate(op.OP_CHANNELS.items()):
            if name == "MR" and t_s >= self._mr_hold_s:
                continue  # held once settled after arming (regressor_series)
            self._lag[j], self._lag[2 + j] = op.lowpass_step(
                self._lag[j], self._lag[2 + j], float(sample.get(ch, nan)), float(t_s), tau
            )
        x = {
            "Pc": self._lag[0] if op.OP_CHANNELS["Pc"] in sample else self._ref["Pc"],
            "MR": self._lag[1] if op.OP_CHANNELS["MR"] in sample else self._ref["MR"],
            "P1": float(sample.get(branch_channel(self.section, "P1"), nan)),
            "T_in": float(sample.get(branch_channel(self.section, "T_in"), nan)),
        }
        values = self._values
        for j, (line, c) in enumerate(zip(self._lines, self.channels, strict=True)):
            values[j] = _z_one(line, float(sample.get(c, nan)), x)
        status = k.redline_step(
            self._state, self._prm, self._lo, self._hi, float(t_s), values, self._trips
        )
        flag = 1.0 if self._trips.any() else 0.0
        trips = dict(zip(self._trip_names, self._trips.tolist(), strict=True))  # 0.0 / 1.0
        return make_step([nan, nan, nan, nan, 0.0, 0.0, flag, status], 0.0, trips)

    def run(self, record: TestRecord) -> Trace:
        n = record.n_samples
        s = self.settings
        # the lagged operating point continues from the state an update() loop would leave
        x = op.regressor_series(
            record, self.section, self._ref, s.lag_s, self._lag, hold_mr_from_s=self._mr_hold_s
        )
        z = np.full((len(self.signals), n), np.nan)
        rows = np.full(len(self.signals), -1, np.int64)
        for j, (sig, c) in enumerate(zip(self.signals, self.channels, strict=True)):
            if c in record:
                z[j] = _z(s, sig, np.asarray(record[c], np.float64), x)
                rows[j] = j
        trips = np.empty((len(self.signals), n), np.bool_)
        flag = np.empty(n, np.bool_)
        status = np.empty(n, np.int8)
        k.redline_run(
            self._state, self._prm, self._lo, self._hi, record.t, z, rows, trips, flag, status
        )
        nan = np.full(n, np.nan)
        info: dict[str, float | str] = {
            f.name: float(getattr(self.settings, f.name)) for f in fields(self.settings)
        }
        info["armed_s"] = armed_seconds(record.t, self.general)
        raw = x if s.lag_s == 0.0 else op.regressor_series(record, self.section, self._ref, 0.0)
        info["operating_point"] = self.range_note(record.t, raw)
        return Trace(
            diagnoser=self.name,
            section=self.section,
            t=record.t,
            estimate=nan,
            variance=nan.copy(),
            residual=nan.copy(),
            normalised=nan.copy(),
            s1=np.zeros(n),
            s2=np.zeros(n),
            threshold=0.0,
            flag=flag,
            status=status,
            measured_channel=None,
            extra={f"trip.{s}": trips[j] for j, s in enumerate(self.signals)},
            info=info,
        )

    def range_note(self, t: np.ndarray, x: Mapping[str, np.ndarray]) -> str:
        """One line: whether the armed operating point ``x`` (as measured, not lagged) stays in
        the calibrated range (its 1st and 99th percentiles against ``<x>_lo``/``<x>_hi``, 2 %
        of the span tolerated)."""
        armed = (t >= self._prm[1]) & (t < self._prm[2])
        out = []
        for key, name in OP_RANGE.items():
            lo, hi = getattr(self.settings, f"{key}_lo"), getattr(self.settings, f"{key}_hi")
            if not (math.isfinite(lo) and math.isfinite(hi)):
                continue
            v = x[name][armed]
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            tol = 0.02 * max(hi - lo, 1e-9 * abs(hi))
            a, b = np.percentile(v, [1.0, 99.0])
            if a < lo - tol:
                out.append(f"{_fmt(name, float(a))} < {_fmt(name, lo).split(' ', 1)[1]}")
            if b > hi + tol:
                out.append(f"{_fmt(name, float(b))} > {_fmt(name, hi).split(' ', 1)[1]}")
        if not any(math.isfinite(self.settings.band(sig)) for sig in self.signals):
            return "no operating-point band (uncalibrated)"
        if out:
            return "outside the calibrated range: " + ", ".join(out) + " (bands extrapolated)"
        return "inside the calibrated range"


def calibrate_bands(
    current: RedlineSettings, nominal: NominalBranch
) -> tuple[RedlineSettings, list[str]]:
    """Operating-point bands of every channel fitted on the nominal tests' armed windows
    (:func:`workbench.diag.oppoint.fit_signal`), the calibrated range of the operating point,
    and the notes on what was left out. Options (``nominal.options``): ``redline_band_factor``
    (2.5; temperatures ``redline_band_factor_k``, 3.5: their model error after a throttle
    step, through the wall's lag and conductance spread, exceeds what a few tests show),
    ``redline_min_time_s`` (0.5 s), ``redline_lag_s`` (lag of Pc and MR, 1 s). The channels
    arm ``settle_s`` after the others: the longest start-up transient of a model's
    residual (see :func:`~workbench.diag.oppoint.fit_signal`)."""
    opts = nominal.options
    factor = float(opts.get("redline_band_factor", 2.5))
    factor_k = float(opts.get("redline_band_factor_k", 3.5))
    lag = float(opts.get("redline_lag_s", 1.0))
    sec = nominal.section
    wins = [w for w in nominal.windows if w.n_samples > 20]
    if not wins:
        return current, ["no nominal samples: bands left open"]
    # the reference point: the mean over the nominal tests
    raw = [op.regressor_series(w, sec, {}, 0.0) for w in wins]
    ref = {}
    for name in ("Pc", "MR", "P1", "T_in"):
        v = np.concatenate([r[name] for r in raw])
        v = v[np.isfinite(v)]
        ref[name] = float(np.mean(v)) if v.size else math.nan
    changes: dict[str, float] = {"lag_s": lag, "pc_ref": 0.0, "mr_ref": 0.0}
    for key, name in OP_RANGE.items():
        v = np.concatenate([r[name] for r in raw])
        v = v[np.isfinite(v)]
        if v.size:
            changes[f"{key}_lo"], changes[f"{key}_hi"] = (float(np.min(v)), float(np.max(v)))
    for name, key in (("Pc", "pc_ref"), ("MR", "mr_ref")):
        if math.isfinite(ref[name]):
            changes[key] = ref[name]
        else:
            ref[name] = 0.0
    t_blocks: list[np.ndarray] = []
    x_blocks: list[dict[str, np.ndarray]] = []
    y_blocks: dict[str, list[np.ndarray]] = {sig: [] for sig in BRANCH_SIGNALS}
    for w in wins:
        n_block = max(int(round(op.BLOCK_S * w.sample_rate_hz)), 1)
        x = op.regressor_series(w, sec, ref, lag)
        x_blocks.append({name: op.block_means(v, n_block) for name, v in x.items()})
        t_blocks.append(op.block_means(w.t - w.t[0], n_block))
        for sig in BRANCH_SIGNALS:
            ch = branch_channel(sec, sig)
            v = np.asarray(w[ch], np.float64) if ch in w else np.full(w.n_samples, np.nan)
            y_blocks[sig].append(op.block_means(v, n_block))
    notes: list[str] = []
    settle = 0.0
    for sig in BRANCH_SIGNALS:
        if not any(np.isfinite(b).any() for b in y_blocks[sig]):
            continue
        # at least NOISE_FLOOR sensor sigmas: the trip compares single samples
        floor = NOISE_FLOOR * float(nominal.sigma.get(sig, 0.0))
        f = factor_k if sig in TEMPERATURES else factor
        m = op.fit_signal(sig, y_blocks[sig], x_blocks, ref, f, t_blocks, floor)
        settle = max(settle, m.settle_s)
        key = sig.lower()
        changes[f"{key}_ref"] = m.ref
        changes[f"{key}_band"] = m.band if m.band > 0.0 else math.inf
        for r in op.REGRESSORS[sig]:
            changes[f"{key}_per_{r.lower()}"] = m.coef.get(r, 0.0)
        notes += [f"redline/{sec} {sig}: {n}" for n in m.notes]
    changes["min_time_s"] = float(opts.get("redline_min_time_s", 0.5))
    changes["settle_s"] = settle
    out = replace(
        current,
        **changes,
        **{
            f"{s.lower()}_{e}": v
            for s in BRANCH_SIGNALS
            for e, v in (("min", -math.inf), ("max", math.inf))
        },
    )
    return out, notes
