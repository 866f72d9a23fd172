"""The wall and heating relations on simulated tests (ideal profile): the wall relation sees a
0.02 K/s wall-probe drift within 10 s and stays silent on nominal firings; both stay silent
through an L1 (the chamber moves every wall alike) and move with the signs of the signature
table."""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import numpy as np
import pytest

from workbench.diag import default_settings
from workbench.diag.base import Trace
from workbench.diag.isolation import SIGNATURES
from workbench.diag.sensor import calibrate_sensors
from workbench.diag.sensor.registry import run_checks
from workbench.diag.sensor.settings import SensorSettings
from workbench.diag.settings import Settings
from workbench.record import Fault, TestRecord
from workbench.sim import SimSpec, simulate

RATE, DURATION, ONSET = 500.0, 26.0, 12.0


def _sim(seed: int, faults: Sequence[Fault] = ()) -> TestRecord:
    spec = SimSpec(test_id=f"W{seed}", duration_s=DURATION, rate_hz=RATE, seed=seed,
                   faults=tuple(faults))  # fmt: skip
    return simulate(spec).record


@cache
def _calibrated() -> tuple[Settings, SensorSettings]:
    s = default_settings(RATE)
    return s, calibrate_sensors([_sim(9100), _sim(9101)], s)


def _walls(seed: int, faults: Sequence[Fault] = (), check: str = "wall") -> dict[str, Trace]:
    """The ``check`` relation (``wall`` or ``heating``) of every branch, by branch."""
    s, sensor = _calibrated()
    rec: TestRecord = _sim(seed, faults)
    return {tr.section: tr for tr in run_checks(rec, s, sensor, checks=[check])}


def _sign(tr: Trace) -> int:
    up = (tr.flag & (tr.s1 > tr.threshold)).any()
    down = (tr.flag & (tr.s2 > tr.threshold)).any()
    return int(up) - int(down)


def test_a_wall_probe_drift_is_seen_within_10_s_and_nominal_firings_stay_silent() -> None:
    drift = Fault("drift", "V2", ONSET, 0.01, 0.02, channel="V2.T_wall")  # 0.02 K/s
    walls = _walls(200, [drift])
    assert set(walls) == {"M", "V1", "V2", "V3", "T"}
    first = walls["V2"].first_alarm_s
    assert first is not None and ONSET < first < ONSET + 10.0
    assert _sign(walls["V2"]) == +1
    for sec, tr in walls.items():
        if sec != "V2":
            assert not tr.flag.any(), sec  # the median of the others does not echo it
    for seed in (201, 202):
        assert not any(tr.flag.any() for tr in _walls(seed).values())


@pytest.mark.parametrize("check", ["wall", "heating"])
def test_an_l1_moves_every_wall_alike_and_the_relation_stays_silent(check: str) -> None:
    l1 = [Fault("L1", "GH2", ONSET, 0.01, 0.3)]
    rec = _sim(203, l1)
    wall = rec["V2.T_wall"]
    assert np.mean(wall[rec.t > ONSET + 3.0]) - np.mean(wall[rec.t < ONSET]) > 20.0
    walls = _walls(203, l1, check)
    assert len(walls) == 5 and not any(tr.flag.any() for tr in walls.values())


@pytest.mark.parametrize(
    ("fault", "signal"),
    [
        (Fault("bias", "V2", ONSET, 0.01, 3.0, channel="V2.T_wall"), "T_wall"),
        (Fault("bias", "V2", ONSET, 0.01, 3.0, channel="V2.T_in"), "T_in"),
        (Fault("bias", "V2", ONSET, 0.01, 3.0, channel="V2.T_out"), "T_out"),
        (Fault("bias", "V2", ONSET, 0.01, 0.05, channel="V2.Q"), "Q"),
        (Fault("L3", "V2", ONSET, 0.01, 0.3), "L3"),
        (Fault("L2", "V2", ONSET, 0.01, 0.3), "L2"),
    ],
)
def test_the_residuals_move_with_the_sign_of_the_signature_table(fault: Fault, signal: str) -> None:
    for check in ("wall", "heating"):
        tr = _walls(204, [fault], check)["V2"]
        assert _sign(tr) == SIGNATURES[signal].get(check, 0), check
        assert not tr.flag[tr.t < ONSET].any()
