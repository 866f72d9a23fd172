"""The ideal profile is frozen: a short simulation's outputs hash to a value recorded before the
realistic profile existed, so a change to the ideal path (which would make the shipped
``campaigns/campaign_2014`` stale) fails here."""

from __future__ import annotations

import hashlib

from workbench.record import Fault, OperatingPoint
from workbench.sim import SimSpec, simulate
from workbench.sim.presets import preset_specs

#: sha256 of (t, data, channel names) of record, truth and internal, computed on the simulator
#: before the realistic profile was added
IDEAL_DIGEST = "91e50eb5a6b3dde9ecd2c3656fb2eefa6ca2791714c557f506a6ec5d7d7288b3"


def _digest(result) -> str:
    h = hashlib.sha256()
    for rec in (result.record, result.truth, result.internal):
        h.update(rec.t.tobytes())
        h.update(rec.data.tobytes())
        h.update(repr(rec.channels).encode())
    return h.hexdigest()


#: The pinned test: a leak, a sensor bias and a dropout on the ideal profile.
IDEAL_SPEC = SimSpec(
    test_id="H01",
    duration_s=3.0,
    rate_hz=200.0,
    seed=7,
    operating_point=OperatingPoint(32.0, 4.7),
    faults=(
        Fault("L3", "V2", 1.0, 0.01, 0.3),
        Fault("bias", "V1", 1.5, 0.0, 2000.0, channel="V1.P2"),
        Fault("dropout", "M", 0.5, 0.0, 0.1, channel="M.Q"),
    ),
)


def test_ideal_simulation_is_bit_identical():
    assert _digest(simulate(IDEAL_SPEC)) == IDEAL_DIGEST


def test_campaign_2014_specs_are_ideal():
    specs = preset_specs("campaign_2014")
    assert len(specs) == 11
    assert all(s.profile == "ideal" for s in specs)
