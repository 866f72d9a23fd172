"""The calibration guard (workbench/diag/guard.py): no settings that false-alarm on their own
nominal tests, in sample or left out, without a warning; few tests widen or disable."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from workbench.diag.calibrate import calibrate_guarded
from workbench.diag.guard import MAX_WIDEN, guard, held_peak
from workbench.diag.pipeline import Pipeline
from workbench.diag.sensor import sensor_settings_of
from workbench.diag.settings import load_settings, save_settings, settings_hash


@pytest.fixture(scope="module")
def two_points():
    """The issue's reproduction, small: two nominal tests at two operating points (Pc 30 and
    32.5 bar, MR 4.5 and 4.01), whose T_out offsets differ by several K."""
    from workbench.record import OperatingPoint
    from workbench.sim import SimSpec, simulate

    points = (OperatingPoint(30.0, 4.5), OperatingPoint(32.5, 4.01))
    return [
        simulate(
            SimSpec(
                test_id=f"T0{i + 1}", duration_s=20.0, rate_hz=100.0, seed=50 + i, operating_point=p
            )  # fmt: skip
        ).record
        for i, p in enumerate(points)
    ]


@pytest.fixture(scope="module")
def guarded_two(two_points):
    return calibrate_guarded(two_points)


def test_held_peak_is_the_largest_level_held_for_the_time():
    t = np.arange(10) * 0.1
    x = np.array([0, 3, 3, 3, 0, 5, 0, 0, 2, 2], float)
    assert held_peak(x, t, 0.0) == 5.0
    assert held_peak(x, t, 0.2) == 3.0  # three samples span 0.2 s
    assert held_peak(x, t, 0.1) == 3.0
    assert held_peak(x, t, 5.0) == 0.0


def test_two_tests_give_no_false_alarm_in_sample_nor_left_out_and_warn(two_points, guarded_two):
    """Before the guard every branch's redline tripped at arming on both tests and the verdict
    was L1 on each; now the redlines' bands carry the two tests' spread (quantile bounded),
    the warning says so with the tests needed, and nothing alarms in sample or left out."""
    g = guarded_two
    text = "\n".join(g.warnings)
    assert "2 nominal tests give 1 degree(s) of freedom" in text and "3 tests needed" in text
    for key, (ins, loo) in g.false_alarms().items():
        assert ins == 0.0, key
        assert loo == 0.0, key
    sensor = sensor_settings_of(None, g.settings)
    for rec in two_points:
        analysis = Pipeline(g.settings, sensor, workers=1).analyse(rec)
        assert not any(tr.flag.any() for tr in analysis.traces), rec.meta.test_id
        spans = analysis.verdict.spans if analysis.verdict is not None else []
        assert not any("L1" in str(s) for s in spans)


def test_one_test_disables_the_redlines_and_says_why(two_points):
    g = calibrate_guarded(two_points[:1])
    assert any("redline/" in w and "disabled" in w and "3 tests needed" in w for w in g.warnings)
    assert any(w.startswith("1 nominal test: no leave-one-out") for w in g.warnings)
    for b in g.settings.table("redline").values():
        assert all(math.isinf(b.band(s)) for s in ("P1", "P2", "Q", "T_in", "T_out", "T_wall"))


def _events(settings, records, key):
    sensor = sensor_settings_of(None, settings)
    n = 0
    for rec in records:
        for tr in Pipeline(settings, sensor, workers=1).analyse(rec).traces:
            if tr.key == key:
                f = tr.flag.astype(np.int8)
                n += int(np.count_nonzero(np.diff(f, prepend=0) == 1))
    return n


def test_a_relation_alarming_left_out_is_widened_then_silent(two_points, guarded_two):
    """A relation whose leave-one-out calibration alarms (here made so by a threshold a
    tenth of its design) is widened until those firings are silent, or disabled beyond
    MAX_WIDEN; a warning names it either way."""
    base = guarded_two.settings
    key = "energy/V2"
    sensor = base.sensor
    assert sensor is not None

    def sharp(settings):
        s = settings.sensor
        r = s.relations[key]
        rel = {**s.relations, key: replace(r, lambda_=r.lambda_ * 0.02)}
        return settings.with_sensor(replace(s, relations=rel))

    assert _events(sharp(base), two_points, key) > 0  # the tampered design does alarm
    out = guard(base, two_points, lambda recs: sharp(base))
    unit = next(u for u in out.units if u.key == key)
    assert unit.loo > unit.design and unit.in_sample == 0.0
    assert unit.factor > 1.0
    assert any(w.startswith(f"{key} widened") or w.startswith(f"{key} disabled")
               for w in out.warnings)  # fmt: skip
    assert out.false_alarms()[key] == (0.0, 0.0)
    # in sample: the tampered settings themselves are widened until silent
    inside = guard(sharp(base), two_points)
    u = next(u for u in inside.units if u.key == key)
    assert u.in_sample > 0.0
    if u.factor <= MAX_WIDEN:
        assert _events(inside.settings, two_points, key) == 0
    else:
        assert math.isinf(inside.settings.sensor.relations[key].lambda_)


def test_a_diagnoser_beyond_the_bound_is_disabled(two_points, guarded_two):
    base = guarded_two.settings
    sharp = base.with_section("KF-P", "V1", lambda_=1e-3)
    out = guard(sharp, two_points)
    unit = next(u for u in out.units if u.key == "KF-P/V1")
    assert math.isinf(unit.factor)
    assert math.isinf(out.settings.get("KF-P", "V1").persist_s)
    assert any(w.startswith("KF-P/V1 disabled") and f"more than {MAX_WIDEN:g} x" in w
               for w in out.warnings)  # fmt: skip
    assert _events(out.settings, two_points, "KF-P/V1") == 0


def test_guarded_settings_round_trip(tmp_path, two_points, guarded_two):
    """Widened lambdas, a disabled relation (lambda inf), a disabled redline band (inf) and
    the relations' between-test spread survive the file."""
    s = guarded_two.settings
    sensor = s.sensor
    r = sensor.relations["wall/V3"]
    s = s.with_sensor(
        replace(sensor, relations={**sensor.relations, "wall/V3": replace(r, lambda_=math.inf)})
    )
    s = s.with_section("redline", "M", t_out_band=math.inf)  # fmt: skip
    path = tmp_path / "g.toml"
    save_settings(s, path, header=[f"warning: {w}" for w in guarded_two.warnings])
    back = load_settings(path)
    assert settings_hash(back) == settings_hash(s)
    assert math.isinf(back.sensor.relations["wall/V3"].lambda_)
    assert back.sensor.relations["energy/V2"].between == pytest.approx(
        s.sensor.relations["energy/V2"].between, rel=1e-6
    )
    assert "# warning: redline/" in path.read_text()
