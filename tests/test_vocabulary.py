"""The fault vocabulary: one threshold for quick/slow, one fault text, one alarm count."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.evaluate.metrics import alarm_events as alarm_events_in
from workbench.io.summary import describe_fault
from workbench.record import Fault
from workbench.replay.logger import fault_label
from workbench.vocabulary import (
    INTENSITIES,
    QUICK_MAX_S,
    TRANSIENTS,
    alarm_events,
    fault_text,
    nominal_text,
    transient_name,
)


@pytest.mark.parametrize(
    ("ramp_s", "name"),
    [(0.0, "quick"), (0.01, "quick"), (0.1, "quick"), (0.2, "slow"), (2.0, "slow")],
)
def test_one_quick_slow_threshold(ramp_s, name):
    assert transient_name(ramp_s) == name
    # the lane label and the info line agree with it
    fault = Fault("L3", "V2", 5.0, ramp_s, 0.3)
    assert fault_label(fault).endswith(name)
    assert f", {name} (" in describe_fault(fault)


def test_the_levels_name_their_values():
    assert {n: transient_name(s) for n, s in TRANSIENTS.items()} == {
        "quick": "quick",
        "slow": "slow",
    }
    assert TRANSIENTS["quick"] <= QUICK_MAX_S < TRANSIENTS["slow"]
    assert list(INTENSITIES) == ["low", "mid", "max"]


def test_fault_text():
    f = Fault("L3", "V2", 16.0, 0.01, 0.5)
    assert fault_text(f) == "L3 V2 at 16.000 s"
    assert fault_text(f, sign=True) == "L3 V2 at +16.000 s"
    assert fault_text(f, details=True) == "L3 V2 at 16.000 s, quick (0.01 s), intensity 0.5"
    drift = Fault("drift", "V3", 30.0, 0.0, 0.05, channel="V3.T_out")
    assert fault_text(drift, details=True) == "drift V3.T_out at 30.000 s, intensity 0.05"


def test_nominal_flag_words():
    assert [nominal_text(v) for v in (True, False, None)] == [
        "nominal",
        "anomalous",
        "not annotated",
    ]


def test_alarm_events_count_rising_edges():
    flag = np.array([1, 1, 0, 0, 1, 0, 1, 1], dtype=bool)
    assert alarm_events(flag) == 3
    assert alarm_events(np.zeros(0, dtype=bool)) == 0
    assert alarm_events(~flag) == 2
    t = np.arange(flag.size, dtype=float)
    # the windowed count of the benchmark is the same definition on the window
    assert alarm_events_in(flag, t, (1.0, 5.0)) == 2 == alarm_events(flag[1:6])
