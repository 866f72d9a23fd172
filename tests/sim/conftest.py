"""Shared simulations for the simulator tests (module-scoped: each runs once)."""

from __future__ import annotations

import pytest

from workbench.record import Fault
from workbench.sim import SimSpec, simulate

#: short test: ignition at 2 s, 14 s of test time (steady from about 5 s); faults at 8 s
DURATION_S = 14.0
ONSET_S = 8.0


@pytest.fixture(scope="session")
def nominal():
    return simulate(SimSpec(test_id="N", duration_s=DURATION_S, seed=1))


def _faulty(kind: str, section: str, intensity: float = 0.5, transient_s: float = 0.01):
    spec = SimSpec(
        test_id=kind,
        duration_s=DURATION_S,
        seed=1,
        faults=(Fault(kind, section, ONSET_S, transient_s, intensity),),
    )
    return simulate(spec)


@pytest.fixture(scope="session")
def l1_max():
    return _faulty("L1", "GH2")


@pytest.fixture(scope="session")
def l2_max():
    return _faulty("L2", "V2")


@pytest.fixture(scope="session")
def l3_max():
    return _faulty("L3", "V2")
