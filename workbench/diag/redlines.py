"""Redlines: today's bench practice, the baseline every model-based diagnoser is compared with.

Each water channel of a branch has a band ``[min, max]`` [SI]; a channel trips when it stays
outside its band for at least ``min_time_s``. The branch flag is raised while any channel is
tripped; each channel's trip is kept in ``Trace.extra["trip.<signal>"]``. Armed in the same
window as the other diagnosers (start-up and shutdown cross every steady-state band).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from workbench.channels import BRANCH_SIGNALS, branch_channel
from workbench.diag import kernels as k
from workbench.diag.base import Step, Trace
from workbench.diag.engine import armed_seconds, make_step
from workbench.diag.settings import General, RedlineSettings
from workbench.record import TestRecord

__all__ = ["Redline"]


class Redline:
    name: ClassVar[str] = "redline"
    signals: ClassVar[tuple[str, ...]] = tuple(BRANCH_SIGNALS)

    def __init__(
        self, section: str, settings: RedlineSettings, general: General | None = None
    ) -> None:
        self.section = section
        self.settings = settings
        self.general = general if general is not None else General()
        self._lo = np.array([settings.limits(s)[0] for s in self.signals])
        self._hi = np.array([settings.limits(s)[1] for s in self.signals])
        g = self.general
        self._prm = np.array([settings.min_time_s, g.start_s, g.stop_s])
        self._state = np.zeros(1 + len(self.signals))
        self._values = np.zeros(len(self.signals))
        self._trips = np.zeros(len(self.signals))
        self.channels = tuple(branch_channel(section, s) for s in self.signals)
        self.reset()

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
        return make_step([nan, nan, nan, nan, 0.0, 0.0, flag, status], 0.0)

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
            key: float(getattr(self.settings, key)) for key in self.settings.__dataclass_fields__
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
