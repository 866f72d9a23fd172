"""Base of the analytical-redundancy checks: a residual between channels that holds in the
nominal circuit, its mu0 learnt on the test's first armed seconds, and a CUSUM on it whose
threshold is designed for the bench-wide false-alarm target (see ``docs/diagnosers.md``).

A throttle step (the chamber pressure moving by more than ``throttle_step_pa`` within a second)
moves every steady-state relation while the walls re-settle: on a whole record (:meth:`run`)
each relation is disarmed from the step's start, waits ``settle_s`` after its end, and learns
a fresh mu0 at the new operating point. The streaming :meth:`update` does not see steps.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workbench.diag.base import Trace
from workbench.diag.sensor import base as b
from workbench.diag.sensor.settings import SensorSettings
from workbench.record import TestRecord

__all__ = ["RelationCheck", "throttle_steps", "PC_CHANNEL"]

PC_CHANNEL = "chamber.Pc"


def throttle_steps(
    t: np.ndarray, pc: np.ndarray, step_pa: float, window_s: float = 0.5, lag_s: float = 1.0
) -> list[tuple[float, float]]:
    """Throttle steps of a record: ``(start, end)`` test times [s] where the chamber pressure's
    ``window_s`` moving mean differs by more than ``step_pa`` [Pa] from its value ``lag_s``
    earlier (the start is moved ``lag_s`` back, to when the change began)."""
    if t.size < 3:
        return []
    rate = (t.size - 1) / max(float(t[-1] - t[0]), 1e-12)
    w, lag = max(int(round(window_s * rate)), 1), max(int(round(lag_s * rate)), 1)
    ok = np.isfinite(pc)
    c = np.concatenate(([0.0], np.cumsum(np.where(ok, pc, 0.0))))
    n = np.concatenate(([0], np.cumsum(ok)))
    mean = np.full(t.size, np.nan)
    cnt = n[w:] - n[:-w]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean[w - 1 :] = np.where(cnt > 0, (c[w:] - c[:-w]) / np.maximum(cnt, 1), np.nan)
    change = np.zeros(t.size, dtype=bool)
    with np.errstate(invalid="ignore"):
        change[lag:] = np.abs(mean[lag:] - mean[:-lag]) > step_pa
    out: list[tuple[float, float]] = []
    idx = np.flatnonzero(change)
    if idx.size == 0:
        return out
    breaks = np.flatnonzero(np.diff(idx) > 1)
    for a, z in zip(np.r_[0, breaks + 1], np.r_[breaks, idx.size - 1], strict=True):
        out.append((float(t[idx[a]]) - lag_s, float(t[idx[z]])))
    return out


class RelationCheck(b.SensorCheck):
    """A residual check; subclasses give ``inputs`` (channel names in the kernel's order)
    and ``extra_parameters`` (appended after the common block)."""

    #: signals whose sensor faults move this residual (for the signature table and isolation)
    involves: ClassVar[tuple[str, ...]] = ()
    has_cusum: ClassVar[bool] = True
    settings: SensorSettings
    _steps_text: str = ""

    def inputs(self) -> tuple[str, ...]:
        raise NotImplementedError

    def extra_parameters(self) -> list[float]:
        return []

    def _setup(self) -> None:
        rel = self.settings.relation(self.name, self.section)
        g, sg = self.general, self.settings.general
        self.relation_settings = rel
        self.channels = self.inputs()
        prm = [0.0] * b.N_RELATION_P
        prm[b.R_CONST], prm[b.R_SIGMA] = rel.constant, rel.sigma
        prm[b.R_DELTA], prm[b.R_LAM] = rel.delta, rel.lambda_
        prm[b.R_START], prm[b.R_STOP], prm[b.R_LEARN] = g.start_s, g.stop_s, sg.learn_s
        self._prm = np.array(prm + self.extra_parameters(), dtype=np.float64)
        self.threshold = float(rel.lambda_ * rel.delta)
        self.n_state = b.N_RELATION_X

    def _init_state(self) -> None:
        b.relation_init(self._state)

    def run(self, record: TestRecord) -> Trace:
        """The whole test from a fresh state, re-learnt after each throttle step (module
        docstring); without steps, one pass from the current state."""
        steps = []
        if PC_CHANNEL in record and record.n_samples > 2:
            steps = throttle_steps(
                record.t, record[PC_CHANNEL], self.settings.general.throttle_step_pa
            )
            steps = [
                (a, z) for a, z in steps if a < self._prm[b.R_STOP] and z > self._prm[b.R_START]
            ]
        if not steps:
            return super().run(record)
        t = record.t
        x = np.full((len(self.channels), t.size), np.nan)
        for j, c in enumerate(self.channels):
            x[j] = record[c]
        out = np.empty((self.n_out, t.size))
        start, stop = float(self._prm[b.R_START]), float(self._prm[b.R_STOP])
        edges = [(-np.inf, start, steps[0][0])]
        for k, (_, z) in enumerate(steps):
            nxt = steps[k + 1][0] if k + 1 < len(steps) else np.inf
            edges.append((steps[k][0], z + self.settings.general.settle_s, nxt))
        for lo, arm, hi in edges:
            sel = (t >= lo) & (t < hi)
            if not sel.any():
                continue
            prm = self._prm.copy()
            prm[b.R_START], prm[b.R_STOP] = max(start, arm), min(stop, hi)
            self.reset()
            seg = np.empty((self.n_out, int(sel.sum())))
            type(self).run_kernel(self._state, prm, t[sel], np.ascontiguousarray(x[:, sel]), seg)
            out[:, sel] = seg
        self._steps_text = ", ".join(f"{a:.2f}-{z:.2f} s" for a, z in steps)
        try:
            return self._trace(t, out)
        finally:
            self._steps_text = ""

    def _info(self) -> dict[str, float | str]:
        r = self.relation_settings
        info: dict[str, float | str] = {
            "constant": r.constant, "sigma": r.sigma, "sigma_lr": r.sigma_lr,
            "wander": r.wander, "delta": r.delta, "lambda": r.lambda_}  # fmt: skip
        if self._steps_text:
            info["throttle_steps"] = self._steps_text
        return info
