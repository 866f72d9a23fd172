"""Pure helpers of the logger: transitions, flag states, alarm lane and events, labels."""

from __future__ import annotations

import numpy as np

from workbench.diag.base import Status, Trace
from workbench.record import Fault
from workbench.replay import layout, logger


def _trace(
    flag: list[bool], status: list[int] | None = None, d: str = "PI", s: str = "V2"
) -> Trace:
    n = len(flag)
    t = np.arange(n) * 0.5 - 1.0
    nan = np.full(n, np.nan)
    st = np.array(status if status is not None else [0] * n, dtype=np.int8)
    return Trace(d, s, t, nan, nan, nan, nan, nan, nan, np.nan, np.array(flag), st)


def test_transitions() -> None:
    assert logger.transitions(np.array([], dtype=np.int8)).tolist() == []
    assert logger.transitions(np.array([1, 1, 2, 2, 1])).tolist() == [0, 2, 4]
    assert logger.transitions(np.array([3])).tolist() == [0]


def test_flag_lane_states() -> None:
    w = int(Status.WARMUP)
    tr = _trace([False, False, True, True, False, False], [w, 0, 0, 0, 0, w])
    assert logger.flag_codes(tr).tolist() == [0, 1, 2, 2, 1, 3]
    idx, states = logger.flag_transitions(tr)
    assert idx.tolist() == [0, 1, 2, 4, 5]
    # after the diagnoser disarms the lane never reads "ok" (nothing judges there)
    assert states == ["warm-up", "ok", "ALARM", "ok", "disarmed"]


def test_alarm_transitions_text() -> None:
    tr = _trace([False, True, True, False, True])
    assert logger.alarm_transitions(tr) == [
        (1, "PI V2 alarm at -0.500 s", "WARN"),
        (3, "PI V2 cleared at +0.500 s", "INFO"),
        (4, "PI V2 alarm at +1.000 s", "WARN"),
    ]
    assert logger.alarm_transitions(_trace([False, False])) == []
    # in the recording each line names its test
    assert logger.alarm_transitions(tr, "T08")[0][1] == "T08 · PI V2 alarm at -0.500 s"


def test_alarm_lane_names_the_diagnosers_in_alarm() -> None:
    a = _trace([False, True, True, True, False], d="PI")
    b = _trace([False, False, True, False, False], d="KF-P")
    idx, labels = logger.alarm_lane([a, b])
    assert idx.tolist() == [0, 1, 2, 3, 4]
    assert labels == ["ok", "PI V2", "PI V2, KF-P V2", "PI V2", "ok"]
    empty_idx, empty_labels = logger.alarm_lane([])
    assert empty_idx.size == 0 and empty_labels == []
    idx, labels = logger.alarm_lane([_trace([False] * 4)])
    assert idx.tolist() == [0] and labels == ["ok"]
    w = int(Status.WARMUP)
    idx, labels = logger.alarm_lane([_trace([False, True, False, False], [0, 0, 0, w])])
    assert idx.tolist() == [0, 1, 2, 3] and labels == ["ok", "PI V2", "ok", "disarmed"]


def test_fault_labels() -> None:
    assert logger.fault_label(Fault("L3", "V2", 18.0, 0.01, 0.5)) == "L3 50 % quick"
    assert logger.fault_label(Fault("L2", "V2", 18.0, 2.0, 0.1)) == "L2 10 % slow"
    assert logger.fault_label(Fault("bias", "V2", 1.0, channel="V2.P1")) == "bias V2.P1"


def test_logged_values_precision() -> None:
    x = np.array([1.0 / 3.0, 1e-300, np.nan, 2.5e6 + 0.123456789])
    f32 = logger.logged_values(x, "float32")
    assert f32.dtype == np.float64
    np.testing.assert_array_equal(f32, x.astype(np.float32).astype(np.float64))
    np.testing.assert_array_equal(logger.logged_values(x, "float64"), x)
    assert logger.test_time_ns(np.array([-2.0, 0.0, 18.2315])).tolist() == [
        -2_000_000_000,
        0,
        18_231_500_000,
    ]


def test_entity_path_parts() -> None:
    assert layout.part("T 01/x") == "T_01_x"
    assert layout.meas_path("T01", "V2.P1") == "/T01/meas/V2"
    assert layout.meas_path("T01", "weird") == "/T01/meas/other"
    assert layout.meas_groups(["V2.P1", "chamber.Pc", "V2.Q"]) == {
        "V2": ["V2.P1", "V2.Q"],
        "chamber": ["chamber.Pc"],
    }
    assert layout.flag_path("T01", "A", "V2", "KF-P") == "/T01/A/V2/KF-P/flag"


def test_redline_trips_lane_and_event_text() -> None:
    tr = _trace([False, True, True, True, False], d="redline")
    tr.extra = {
        "trip.P2": np.array([False, True, True, False, False]),
        "trip.Q": np.array([False, False, True, True, False]),
    }
    idx, labels = logger.trips_lane(tr)
    assert idx.tolist() == [0, 1, 2, 3, 4]
    assert labels == ["ok", "P2", "P2, Q", "Q", "ok"]
    events = logger.alarm_transitions(tr)
    assert events[0] == (1, "redline V2 alarm at -0.500 s (P2)", "WARN")
    assert events[1] == (4, "redline V2 cleared at +1.000 s", "INFO")
    assert logger.trips_lane(_trace([False, True]))[1] == []  # not a redline: no lane
