"""Metrics on hand-built flag sequences (edges: before onset, never, always, window edges)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.evaluate.metrics import (
    Windows,
    alarm_events,
    detection_delay,
    false_detection_rate,
    flag_share,
    good_detection_rate,
    lead_time,
    paper_windows,
    sanity_check,
)
from workbench.record import Fault

RATE_HZ = 100.0
T = np.arange(0.0, 30.0, 1.0 / RATE_HZ)  # test time 0..29.99 s at 100 Hz
W = paper_windows(15.0)  # nominal [5, 15), failure [15, 25)


def flags_between(start_s: float, stop_s: float) -> np.ndarray:
    return (T >= start_s - 1e-9) & (T < stop_s - 1e-9)


def test_paper_windows_are_ten_seconds_either_side_of_onset() -> None:
    assert W.nominal == (5.0, 15.0)
    assert W.failure == (15.0, 25.0)
    assert W.onset_s == 15.0


def test_never_raised() -> None:
    f = np.zeros_like(T, dtype=bool)
    assert good_detection_rate(f, T, W) == 0.0
    assert false_detection_rate(f, T, W) == 0.0
    assert math.isnan(detection_delay(f, T, 15.0))
    assert alarm_events(f, T, W.nominal) == 0


def test_always_raised() -> None:
    f = np.ones_like(T, dtype=bool)
    assert good_detection_rate(f, T, W) == pytest.approx(100.0)
    assert false_detection_rate(f, T, W) == pytest.approx(100.0)
    assert detection_delay(f, T, 15.0) == 0.0  # already in alarm when the failure starts
    assert alarm_events(f, T, W.nominal) == 1  # one standing alarm, not one per sample


def test_flag_from_onset_exactly_fills_failure_window_only() -> None:
    f = flags_between(15.0, 30.0)
    assert good_detection_rate(f, T, W) == pytest.approx(100.0)
    assert false_detection_rate(f, T, W) == pytest.approx(0.0)
    assert detection_delay(f, T, 15.0) == pytest.approx(0.0)


def test_flag_ending_exactly_at_nominal_window_start_is_not_counted() -> None:
    f = flags_between(0.0, 5.0)  # last raised sample at 4.99 s, held until 5.00 s
    assert false_detection_rate(f, T, W) == pytest.approx(0.0)
    assert alarm_events(f, T, W.nominal) == 0


def test_flag_starting_at_failure_window_end_is_not_counted() -> None:
    f = flags_between(25.0, 30.0)
    assert good_detection_rate(f, T, W) == pytest.approx(0.0)
    assert detection_delay(f, T, 15.0) == pytest.approx(10.0)
    assert math.isnan(detection_delay(f, T, 15.0, until_s=25.0))


def test_partial_detection_and_delay() -> None:
    f = flags_between(17.5, 30.0)  # detected 2.5 s after onset
    assert good_detection_rate(f, T, W) == pytest.approx(75.0)
    assert detection_delay(f, T, 15.0) == pytest.approx(2.5)


def test_alarm_before_onset_counts_as_false_detection_and_zero_delay_if_standing() -> None:
    f = flags_between(12.0, 14.0)  # a 2 s false alarm that clears before the onset
    assert false_detection_rate(f, T, W) == pytest.approx(20.0)
    assert good_detection_rate(f, T, W) == pytest.approx(0.0)
    assert math.isnan(detection_delay(f, T, 15.0))
    standing = flags_between(12.0, 30.0)
    assert detection_delay(standing, T, 15.0) == 0.0
    assert false_detection_rate(standing, T, W) == pytest.approx(30.0)


def test_alarm_events_count_rising_edges() -> None:
    f = flags_between(6.0, 6.5) | flags_between(8.0, 8.01) | flags_between(14.0, 16.0)
    assert alarm_events(f, T, W.nominal) == 3
    assert alarm_events(f, T, (7.0, 15.0)) == 2
    assert alarm_events(f, T, (6.2, 15.0)) == 3  # raised when the window starts: one event


def test_shares_are_time_weighted_on_non_uniform_sampling() -> None:
    t = np.array([0.0, 1.0, 1.5, 4.0, 5.0])  # last sample holds for the median period (1 s)
    f = np.array([True, False, True, False, True])
    # [0, 6): raised over [0,1) + [1.5,4) + [5,6) = 4.5 s
    assert flag_share(f, t, (0.0, 6.0)) == pytest.approx(4.5 / 6.0)
    # window edges between samples: [0.5, 2.0) -> raised [0.5,1) + [1.5,2) = 1 s of 1.5 s
    assert flag_share(f, t, (0.5, 2.0)) == pytest.approx(1.0 / 1.5)
    assert detection_delay(f, t, 1.2) == pytest.approx(0.3)
    assert detection_delay(f, t, 0.5) == 0.0


def test_share_outside_samples_is_nan() -> None:
    assert math.isnan(flag_share(np.ones_like(T, bool), T, (100.0, 110.0)))


def test_misaligned_inputs_raise() -> None:
    with pytest.raises(ValueError, match="aligned"):
        flag_share(np.ones(3, bool), T, W.nominal)


def test_lead_time() -> None:
    assert lead_time(0.2, 1.7) == pytest.approx(1.5)
    assert lead_time(2.0, 1.0) == pytest.approx(-1.0)
    assert math.isnan(lead_time(math.nan, 1.0))
    assert math.isnan(lead_time(0.5, math.nan))


def test_nominal_test_has_no_gd() -> None:
    w = Windows(nominal=(5.0, 15.0))
    assert math.isnan(good_detection_rate(np.ones_like(T, bool), T, w))


FAULT = Fault(kind="L3", section="V2", onset_s=15.0, transient_s=0.01, intensity=0.5)


def test_sanity_check_accepts_good_truth() -> None:
    sanity_check([FAULT], T, W, steady_from_s=3.0)
    sanity_check([], T, Windows(nominal=(5.0, 15.0)))


@pytest.mark.parametrize(
    ("faults", "windows", "message"),
    [
        ([FAULT, FAULT], W, "holds 2 failures"),
        ([Fault("L3", "V2", 15.0, intensity=1.5)], W, "intensity must be in"),
        ([Fault("L3", "V2", 15.0, transient_s=-1.0)], W, "transient_s must be >= 0"),
        ([Fault("L3", "V2", 45.0)], paper_windows(45.0), "outside the test"),
        ([FAULT], Windows(nominal=(5.0, 15.0)), "no failure window"),
        ([FAULT], paper_windows(16.0), "not at the L3 onset 15 s"),
        ([], W, "truth holds no failure"),
        ([Fault("L3", "V2", 25.0)], paper_windows(25.0), "failure window [25, 35) s does not fit"),
        ([Fault("L3", "V2", 8.0)], paper_windows(8.0), "nominal window [-2, 8) s does not fit"),
    ],
)
def test_sanity_check_rejects_bad_truth(faults, windows, message) -> None:
    with pytest.raises(WorkbenchError, match=None) as err:
        sanity_check(faults, T, windows, source="camp/campaign.toml")
    assert message in str(err.value)
    assert str(err.value).startswith("camp/campaign.toml: ")


def test_sanity_check_steady_state() -> None:
    with pytest.raises(WorkbenchError, match="before the steady state"):
        sanity_check([FAULT], T, W, steady_from_s=6.0)


def test_windows_at_and_past_the_last_sample() -> None:
    f = np.ones_like(T, dtype=bool)
    last = float(T[-1])  # 29.99 s, held until 30.00 s
    assert flag_share(f, T, (last, last + 1.0)) == pytest.approx(1.0)  # only its 10 ms count
    assert math.isnan(flag_share(f, T, (last + 0.01, last + 1.0)))
    assert detection_delay(f, T, last + 0.005) == 0.0  # inside the last sample's hold
    assert math.isnan(detection_delay(f, T, last + 0.02))
    assert alarm_events(f, T, (last + 0.02, math.inf)) == 0
    assert alarm_events(f, T, (-math.inf, math.inf)) == 1
