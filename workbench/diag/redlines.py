"""Redlines: today's bench practice, the baseline every model-based diagnoser is compared with.

Each water channel of a branch has a band ``[min, max]`` [SI]; a channel trips when it stays
outside its band for at least ``min_time_s``. The branch flag is raised while any channel is
tripped; each channel's trip is kept in ``Trace.extra["trip.<signal>"]``. Armed in the same
window as the other diagnosers (start-up and shutdown cross every steady-state band).
"""

from __future__ import annotations

import math
from collections.abc import Container, Mapping
from dataclasses import dataclass, fields, replace
from typing import ClassVar

import numpy as np

from workbench.channels import BRANCH_SIGNALS
from workbench.diag import kernels as k
from workbench.diag.base import Diagnoser, NominalBranch, Step, Trace
from workbench.diag.engine import armed_seconds, make_step
from workbench.diag.settings_base import General, Range, num
from workbench.record import TestRecord

__all__ = ["Redline", "RedlineSettings", "TEMPERATURES"]

_BAND = Range(inf=True)
#: Branch signals whose bands are widened by kelvins (the others by a share of the mean).
TEMPERATURES = ("T_in", "T_out", "T_wall")


@dataclass(frozen=True)
class RedlineSettings:
    """Redlines of one branch: band [min, max] per channel [SI], trip after ``min_time_s``."""

    ORDERED: ClassVar[tuple[tuple[str, str, str], ...]] = tuple(
        (f"{s.lower()}_min", f"{s.lower()}_max", "<=") for s in BRANCH_SIGNALS
    )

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

    def limits(self, signal: str) -> tuple[float, float]:
        """(min, max) of branch signal ``signal`` (``"P1"``, ``"T_out"``, ...)."""
        key = signal.lower()
        return getattr(self, f"{key}_min"), getattr(self, f"{key}_max")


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
        self._lo = np.array([settings.limits(s)[0] for s in self.signals])
        self._hi = np.array([settings.limits(s)[1] for s in self.signals])
        g = self.general
        self._prm = np.array([settings.min_time_s, g.start_s, g.stop_s])
        self._state = np.zeros(1 + len(self.signals))
        self._values = np.zeros(len(self.signals))
        self._trips = np.zeros(len(self.signals))
        self._trip_names = tuple(f"trip.{s}" for s in self.signals)
        self.reset()

    @classmethod
    def default_settings(cls, section: str, rate_hz: float) -> RedlineSettings:
        """No band: nothing trips until calibrated or set."""
        return RedlineSettings()

    @classmethod
    def calibrate(cls, current: RedlineSettings, nominal: NominalBranch) -> RedlineSettings:
        """Bands: the nominal min/max widened by ``redline_margin`` of the mean (pressures,
        flow) or by ``redline_margin_k`` kelvins (temperatures)."""
        margin = nominal.options.get("redline_margin", 0.05)
        margin_k = nominal.options.get("redline_margin_k", 10.0)
        changes: dict[str, float] = {}
        for sig, v in nominal.data.items():
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            m = margin_k if sig in TEMPERATURES else margin * abs(float(np.mean(v)))
            changes[f"{sig.lower()}_min"] = float(np.min(v)) - m
            changes[f"{sig.lower()}_max"] = float(np.max(v)) + m
        return replace(current, **changes)

    @classmethod
    def lacking(cls, section: str, present: Container[str]) -> tuple[str, ...]:
        """Redlines run on whatever of their channels are present: they lack something only
        when every channel is absent."""
        absent = super().lacking(section, present)
        return absent if len(absent) == len(cls.signals) else ()

    def reset(self) -> None:
        self._state[:] = 0.0
        self._state[0] = np.nan

    def update(self, t_s: float, sample: Mapping[str, float]) -> Step:
        nan = float("nan")
        values = self._values
        for j, c in enumerate(self.channels):
            values[j] = sample.get(c, nan)
        status = k.redline_step(
            self._state, self._prm, self._lo, self._hi, float(t_s), values, self._trips
        )
        flag = 1.0 if self._trips.any() else 0.0
        trips = dict(zip(self._trip_names, self._trips.tolist(), strict=True))  # 0.0 / 1.0
        return make_step([nan, nan, nan, nan, 0.0, 0.0, flag, status], 0.0, trips)

    def run(self, record: TestRecord) -> Trace:
        n = record.n_samples
        rows = np.array(
            [record.channels.index(c) if c in record else -1 for c in self.channels], np.int64
        )
        trips = np.empty((len(self.signals), n), np.bool_)
        flag = np.empty(n, np.bool_)
        status = np.empty(n, np.int8)
        k.redline_run(
            self._state,
            self._prm,
            self._lo,
            self._hi,
            record.t,
            record.data,
            rows,
            trips,
            flag,
            status,
        )
        nan = np.full(n, np.nan)
        info: dict[str, float | str] = {
            f.name: float(getattr(self.settings, f.name)) for f in fields(self.settings)
        }
        info["armed_s"] = armed_seconds(record.t, self.general)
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
