"""Diagnoser settings: every parameter, per diagnoser and per branch, in one TOML file.

Layout (``docs/diagnosers.md`` lists every key)::

    [general]            start_s, stop_s, end_margin_s, target_false_alarms, firing_s, rate_hz
    [PI.V2]              c0, v0, c_ref, memory_s, sigma_y, + CUSUM keys
    [KF-P.V2]            b, d0, var_d0, qd_rel, sigma_q, sigma_p1, sigma_p2, + CUSUM keys
    [KF-T.V2]            rho_v2_kg, h0, var_h0, qh, qh_warmup, qt, sigma_q, sigma_t_in,
                         sigma_t_wall, sigma_t_out, + CUSUM keys
    [redline.V2]         min_time_s, p1_min, p1_max, ..., t_wall_max

CUSUM keys of every residual: ``mu0``, ``sigma`` (residual noise std on a nominal interval;
for PI the noise of the instantaneous c), ``sigma_lr`` (the residual's long-run std,
autocorrelation included), ``mu0_se`` (uncertainty of mu0 on a new test), ``delta``,
``lambda``, ``persist_s``. Loading is strict: an unknown key, section or diagnoser, or a
value of the wrong type, is a :class:`~workbench.errors.WorkbenchError` naming the file and
the key; a key left out takes its default.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import tomli_w

from workbench.channels import SECTIONS
from workbench.diag.cusum import design_lambda, expected_false_alarms
from workbench.errors import WorkbenchError
from workbench.io.atomic import atomic_output

__all__ = [
    "General",
    "PISettings",
    "KFPSettings",
    "KFTSettings",
    "RedlineSettings",
    "Settings",
    "default_settings",
    "load_settings",
    "save_settings",
    "settings_hash",
    "settings_text",
    "NOMINAL_FLOW_KG_S",
]

#: Nominal branch flows [kg/s] (SPEC section 1), used by the uncalibrated defaults only.
NOMINAL_FLOW_KG_S: dict[str, float] = {"M": 1.5, "V1": 1.2, "V2": 1.2, "V3": 1.2, "T": 2.0}
_DP_NOM_PA = 15e5  # nominal orifice pressure drop P1 - P2 [Pa]
_SIGMA_P_PA = 5000.0  # pressure sensor noise (0.05 bar)
_SIGMA_T_K = 0.3  # temperature sensor noise
#: A priori geometry when a campaign gives no ``[reference]``: SPEC section 1.
NOMINAL_WAVE_SPEED_M_S = 1000.0  # effective wave speed a (hoses)
NOMINAL_VOLUME2_M3 = 3.0e-4  # cavity 2 volume V2
WATER_DENSITY_KG_M3 = 1000.0
_B_NOM = NOMINAL_WAVE_SPEED_M_S**2 / NOMINAL_VOLUME2_M3  # b = a^2 / V2 [Pa s^-1 (kg/s)^-1]
_RHO_V2_KG = WATER_DENSITY_KG_M3 * NOMINAL_VOLUME2_M3  # rho V2 [kg]
#: The false-alarm design tolerates an error of mu0 of this many ``mu0_se``.
MU0_MARGIN = 3.0


@dataclass(frozen=True)
class General:
    """Arming window (test time [s]) and the false-alarm design goal."""

    start_s: float = 3.0  # steady state from about 5 s file time = 3 s after ignition
    stop_s: float = math.inf  # disarm at this test time; inf: never
    end_margin_s: float = 1.5  # archived tests: also disarm this long before the last sample
    # expected false alarms per firing for the whole bench (all residuals of all branches
    # together); each residual gets an equal share (union bound)
    target_false_alarms: float = 0.05
    firing_s: float = 145.0  # armed duration of a firing used for the design [s]
    rate_hz: float = 1000.0  # sample rate used for the design [Hz]

    def for_record(self, t_end_s: float) -> General:
        """The window for a test ending at ``t_end_s`` (shutdown excluded by ``end_margin_s``)."""
        return replace(self, stop_s=min(self.stop_s, t_end_s - self.end_margin_s))


@dataclass(frozen=True)
class _Cusum:
    """CUSUM keys shared by every residual (paper Eq. 12), in the residual's unit."""

    mu0: float = 0.0
    sigma: float = 1.0
    sigma_lr: float = 1.0
    delta: float = 1.0
    lambda_: float = 2.0
    persist_s: float = 0.0
    mu0_se: float = 0.0  # standard uncertainty of mu0 on a new test (between-test spread)

    def expected_false_alarms(self, rate_hz: float, armed_s: float) -> float:
        """Expected false alarms in ``armed_s`` seconds at ``rate_hz`` (Siegmund, long-run
        sigma, mu0 off by ``MU0_MARGIN * mu0_se``; see :mod:`workbench.diag.cusum`)."""
        return expected_false_alarms(
            self.delta, self.lambda_, self.sigma_lr, rate_hz, armed_s, MU0_MARGIN * self.mu0_se
        )


@dataclass(frozen=True)
class PISettings(_Cusum):
    """PI: RLS of c [kg^0.875 s^-0.875 Pa^-0.5]; residual c - c_ref."""

    c0: float = 9.6e-4  # initial estimate
    v0: float = 1e-9  # initial variance [c^2]
    c_ref: float = 9.6e-4  # reference the identified c is compared with
    memory_s: float = 2.0  # forgetting: lambda_f = exp(-dt / memory_s); inf: no forgetting
    sigma_y: float = 6e-3  # flow noise std [kg/s] (RLS measurement weight)


@dataclass(frozen=True)
class KFPSettings(_Cusum):
    """KF-P: EKF on paper Eq. 10; residual = measured P2 - predicted P2 [Pa]."""

    b: float = _B_NOM  # a^2 / V2 [Pa s^-1 (kg/s)^-1]
    d0: float = 3.2e6  # initial d [Pa s^-1 (kg/s)^-0.125 Pa^-0.5]
    var_d0: float = (0.05 * 3.2e6) ** 2  # initial variance of d
    qd_rel: float = 1e-5  # random walk of d: std of d/d0 after one second [s^-0.5]
    sigma_q: float = 6e-3  # flow noise std [kg/s]
    sigma_p1: float = _SIGMA_P_PA  # P1 noise std [Pa]
    sigma_p2: float = _SIGMA_P_PA  # P2 noise std [Pa]


@dataclass(frozen=True)
class KFTSettings(_Cusum):
    """KF-T: EKF on paper Eq. 11; residual = measured T_out - predicted T2 [K]."""

    rho_v2_kg: float = _RHO_V2_KG  # rho V2 [kg]
    h0: float = 1.0  # initial H [s^-1]
    var_h0: float = 1.0  # initial variance of H [s^-2]
    qh: float = 3e-4  # random walk of H while armed: std after one second [s^-1 s^-0.5]
    qh_warmup: float = 1e-2  # the same outside the arming window (H converges in start-up)
    qt: float = 0.05  # model error on T2: std after one second [K s^-0.5]
    sigma_q: float = 6e-3  # flow noise std [kg/s]
    sigma_t_in: float = _SIGMA_T_K  # T_in noise std [K]
    sigma_t_wall: float = _SIGMA_T_K  # T_wall noise std [K]
    sigma_t_out: float = _SIGMA_T_K  # T_out noise std [K]


@dataclass(frozen=True)
class RedlineSettings:
    """Redlines of one branch: band [min, max] per channel [SI], trip after ``min_time_s``."""

    min_time_s: float = 0.1
    p1_min: float = -math.inf
    p1_max: float = math.inf
    p2_min: float = -math.inf
    p2_max: float = math.inf
    q_min: float = -math.inf
    q_max: float = math.inf
    t_in_min: float = -math.inf
    t_in_max: float = math.inf
    t_out_min: float = -math.inf
    t_out_max: float = math.inf
    t_wall_min: float = -math.inf
    t_wall_max: float = math.inf

    def limits(self, signal: str) -> tuple[float, float]:
        """(min, max) of branch signal ``signal`` (``"P1"``, ``"T_out"``, ...)."""
        key = signal.lower()
        return getattr(self, f"{key}_min"), getattr(self, f"{key}_max")


#: TOML table name -> settings class.
DIAGNOSER_TABLES: dict[str, type] = {
    "PI": PISettings,
    "KF-P": KFPSettings,
    "KF-T": KFTSettings,
    "redline": RedlineSettings,
}
_ATTR = {"PI": "pi", "KF-P": "kfp", "KF-T": "kft", "redline": "redline"}


def _toml_key(name: str) -> str:
    return "lambda" if name == "lambda_" else name


def _py_key(key: str) -> str:
    return "lambda_" if key == "lambda" else key


@dataclass(frozen=True)
class Settings:
    """All diagnoser settings: a :class:`General` block and one table per diagnoser and
    branch. Immutable; the ``with_*`` methods return modified copies."""

    general: General = field(default_factory=General)
    pi: Mapping[str, PISettings] = field(default_factory=dict)
    kfp: Mapping[str, KFPSettings] = field(default_factory=dict)
    kft: Mapping[str, KFTSettings] = field(default_factory=dict)
    redline: Mapping[str, RedlineSettings] = field(default_factory=dict)

    def table(self, diagnoser: str) -> Mapping[str, Any]:
        """Per-section settings of ``diagnoser`` ("PI", "KF-P", "KF-T", "redline")."""
        return getattr(self, _ATTR[diagnoser])

    def get(self, diagnoser: str, section: str) -> Any:
        """Settings of one diagnoser on one branch (defaults if the branch is absent)."""
        return self.table(diagnoser).get(section, DIAGNOSER_TABLES[diagnoser]())

    def with_section(self, diagnoser: str, section: str, **changes: Any) -> Settings:
        """A copy with some keys of one diagnoser/branch replaced."""
        table = dict(self.table(diagnoser))
        table[section] = replace(self.get(diagnoser, section), **changes)
        return _with_table(self, diagnoser, table)

    def with_general(self, **changes: Any) -> Settings:
        return replace(self, general=replace(self.general, **changes))

    def with_cusum(
        self,
        lambda_: float | None = None,
        delta_sigma: float | None = None,
        persist_s: float | None = None,
    ) -> Settings:
        """A copy with the CUSUM of every residual overridden: ``lambda_``, and/or
        ``delta = delta_sigma * sigma`` (each residual's own nominal sigma), and/or
        ``persist_s``. The paper's setting is ``with_cusum(lambda_=2.0, delta_sigma=1.0)``."""
        out = self
        for name in ("PI", "KF-P", "KF-T"):
            table = {}
            for section, s in self.table(name).items():
                changes: dict[str, float] = {}
                if lambda_ is not None:
                    changes["lambda_"] = float(lambda_)
                if delta_sigma is not None:
                    changes["delta"] = float(delta_sigma) * s.sigma
                if persist_s is not None:
                    changes["persist_s"] = float(persist_s)
                table[section] = replace(s, **changes)
            out = _with_table(out, name, table)
        return out

    def with_designed_lambda(self, target: float | None = None) -> Settings:
        """A copy where every residual's ``lambda`` is the smallest (>= 2) giving at most
        ``target`` expected false alarms per firing **over all residuals together** (default
        ``general.target_false_alarms``): each of the n residuals is designed for target / n,
        so by the union bound the bench-wide figure is at most ``target``."""
        g = self.general
        total = g.target_false_alarms if target is None else target
        n_residuals = sum(len(self.table(name)) for name in ("PI", "KF-P", "KF-T"))
        goal = total / max(n_residuals, 1)
        out = self
        for name in ("PI", "KF-P", "KF-T"):
            table = {
                section: replace(
                    s,
                    lambda_=design_lambda(
                        s.delta,
                        s.sigma_lr,
                        g.rate_hz,
                        g.firing_s,
                        goal,
                        offset=MU0_MARGIN * s.mu0_se,
                    ),
                )
                for section, s in self.table(name).items()
            }
            out = _with_table(out, name, table)
        return out

    def expected_false_alarms(self) -> dict[str, float]:
        """``"<diagnoser>/<section>"`` -> expected false alarms per firing (design figures)."""
        g = self.general
        return {
            f"{name}/{section}": s.expected_false_alarms(g.rate_hz, g.firing_s)
            for name in ("PI", "KF-P", "KF-T")
            for section, s in self.table(name).items()
        }

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict, as written to TOML."""
        doc: dict[str, Any] = {"general": _as_dict(self.general)}
        for name in DIAGNOSER_TABLES:
            doc[name] = {sec: _as_dict(s) for sec, s in self.table(name).items()}
        return doc


def _with_table(s: Settings, diagnoser: str, table: Mapping[str, Any]) -> Settings:
    """A copy of ``s`` with the per-section table of ``diagnoser`` replaced."""
    changes: dict[str, Any] = {_ATTR[diagnoser]: table}
    return replace(s, **changes)


def _as_dict(obj: Any) -> dict[str, Any]:
    return {_toml_key(f.name): getattr(obj, f.name) for f in fields(obj)}


def default_settings(rate_hz: float = 1000.0) -> Settings:
    """Uncalibrated defaults for all five branches from the SPEC's nominal table, with
    ``delta`` = the residual's expected noise sigma and ``lambda`` designed for
    ``General.target_false_alarms``. :func:`~workbench.diag.calibrate` replaces them with
    figures identified on nominal tests."""
    g = General(rate_hz=rate_hz)
    pi, kfp, kft, red = {}, {}, {}, {}
    for sec in SECTIONS:
        q = NOMINAL_FLOW_KG_S[sec]
        c0 = q**0.875 / math.sqrt(_DP_NOM_PA)
        sq = 0.005 * q
        # per-sample c noise: dc/c = 0.875 dq/q - 0.5 d(dP)/dP
        sc_sample = c0 * math.hypot(0.875 * 0.005, 0.5 * math.sqrt(2) * _SIGMA_P_PA / _DP_NOM_PA)
        memory_s = 2.0
        # PI's sigma is the noise of the instantaneous c (the RLS residual is far smoother);
        # its long-run sigma is the same (an exponential smoother keeps the long-run variance)
        pi[sec] = PISettings(
            c0=c0,
            v0=(0.01 * c0) ** 2,
            c_ref=c0,
            memory_s=memory_s,
            sigma_y=sq,
            sigma=sc_sample,
            sigma_lr=sc_sample,
            delta=sc_sample,
        )
        d0 = _B_NOM * c0
        s_pred = math.hypot(0.875 * 2 * _DP_NOM_PA * 0.005, _SIGMA_P_PA)  # P2 from q, P1
        s_innov = math.hypot(s_pred, _SIGMA_P_PA)
        kfp[sec] = KFPSettings(
            d0=d0,
            var_d0=(0.05 * d0) ** 2,
            sigma_q=sq,
            sigma=s_innov,
            sigma_lr=s_innov,
            delta=s_innov,
        )
        s_t = math.sqrt(2.0) * _SIGMA_T_K
        kft[sec] = KFTSettings(sigma_q=sq, sigma=s_t, sigma_lr=s_t, delta=s_t)
        red[sec] = RedlineSettings()
    return Settings(general=g, pi=pi, kfp=kfp, kft=kft, redline=red).with_designed_lambda()


# --- TOML --------------------------------------------------------------------------------


def _closest(key: str, allowed: list[str]) -> str:
    import difflib

    m = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    return f" (did you mean {m[0]!r}?)" if m else ""


def _parse_block(path: Path, where: str, raw: Any, cls: type, base: Any) -> Any:
    if not isinstance(raw, dict):
        raise WorkbenchError(path, f"{where}: expected a table, got {type(raw).__name__}")
    names = [_toml_key(f.name) for f in fields(cls)]
    changes: dict[str, float] = {}
    for key, value in raw.items():
        if key not in names:
            raise WorkbenchError(path, f"{where}: unknown key {key!r}{_closest(key, names)}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            got = "a boolean" if isinstance(value, bool) else type(value).__name__
            raise WorkbenchError(path, f"{where}.{key}: expected a number, got {got}")
        v = float(value)
        if math.isnan(v):
            raise WorkbenchError(path, f"{where}.{key}: nan is not allowed")
        changes[_py_key(key)] = v
    return replace(base, **changes)


def settings_from_dict(
    doc: Mapping[str, Any], path: str | Path = "<settings>", base: Settings | None = None
) -> Settings:
    """Strictly validated :class:`Settings` from a parsed TOML document; keys left out are
    taken from ``base`` (default: :func:`default_settings`)."""
    path = Path(path)
    base = default_settings() if base is None else base
    allowed = ["general", *DIAGNOSER_TABLES]
    for key in doc:
        if key not in allowed:
            raise WorkbenchError(path, f"top level: unknown table {key!r}{_closest(key, allowed)}")
    general = _parse_block(path, "general", doc.get("general", {}), General, base.general)
    out = replace(base, general=general)
    for name, cls in DIAGNOSER_TABLES.items():
        raw = doc.get(name, {})
        if not isinstance(raw, dict):
            raise WorkbenchError(path, f"{name}: expected a table of sections")
        table = dict(out.table(name))
        for sec, block in raw.items():
            if sec not in SECTIONS:
                raise WorkbenchError(
                    path, f"{name}.{sec}: unknown section {sec!r} (known: {', '.join(SECTIONS)})"
                )
            table[sec] = _parse_block(path, f"{name}.{sec}", block, cls, out.get(name, sec))
        out = _with_table(out, name, table)
    return out


def load_settings(path: str | Path) -> Settings:
    """Read a settings TOML file (strict; see the module docstring)."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise WorkbenchError(path, "no such file") from None
    except IsADirectoryError:
        raise WorkbenchError(path, "is a folder, not a settings file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise WorkbenchError(path, f"not valid TOML: {e}") from None
    return settings_from_dict(doc, path)


def settings_text(settings: Settings) -> str:
    """TOML text of ``settings`` (round-trips exactly through :func:`load_settings`)."""
    return tomli_w.dumps(settings.to_dict())


def save_settings(settings: Settings, path: str | Path) -> Path:
    """Write ``settings`` as TOML, atomically."""
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_text(settings_text(settings), encoding="utf-8")
    return path


def settings_hash(settings: Settings) -> str:
    """Stable 12-hex-digit digest of every value (for provenance in outputs)."""
    text = json.dumps(
        settings.to_dict(), sort_keys=True, allow_nan=True, default=float, separators=(",", ":")
    )
    return hashlib.sha256(text.encode()).hexdigest()[:12]
