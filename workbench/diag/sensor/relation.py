"""Base of the analytical-redundancy checks: a residual between channels that holds in the
nominal circuit, its mu0 learnt on the test's first armed seconds, and a CUSUM on it whose
threshold is designed for the bench-wide false-alarm target (see ``docs/diagnosers.md``)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workbench.diag.sensor import base as b
from workbench.diag.sensor.settings import SensorSettings

__all__ = ["RelationCheck"]


class RelationCheck(b.SensorCheck):
    """A residual check; subclasses give ``inputs`` (channel names in the kernel's order)
    and ``extra_parameters`` (appended after the common block)."""

    #: signals whose sensor faults move this residual (for the signature table and isolation)
    involves: ClassVar[tuple[str, ...]] = ()
    settings: SensorSettings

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

    def _info(self) -> dict[str, float | str]:
        r = self.relation_settings
        return {"constant": r.constant, "sigma": r.sigma, "sigma_lr": r.sigma_lr,
                "delta": r.delta, "lambda": r.lambda_}  # fmt: skip
