"""Each test's own reference, the between-test check, and held (multi-rate) samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.diag import Status, build, calibrate
from workbench.diag.calibrate import fresh_noise_sigma
from workbench.errors import WorkbenchError
from workbench.record import TestRecord

HOLD = 5  # samples per acquisition of the slow channels (100 Hz on a 500 Hz grid)


def _held(record: TestRecord, suffixes: tuple[str, ...] = ("Q", "T_in", "T_out", "T_wall")):
    """The record with the channels ending in ``suffixes`` acquired every HOLD samples and
    held in between (a single-time-base export of a multi-rate acquisition)."""
    data = record.data.copy()
    idx = (np.arange(record.n_samples) // HOLD) * HOLD
    for j, c in enumerate(record.channels):
        if c.endswith(suffixes):
            data[j] = data[j, idx]
    return TestRecord(record.t, data, record.channels, record.meta)


@pytest.fixture(scope="module")
def nominal(make_synth):
    return [make_synth(n=15_000, rate_hz=500.0, seed=s, sections=("V2",)) for s in (21, 22)]


def test_noise_on_fresh_samples_matches_the_native_channel(nominal):
    native = fresh_noise_sigma(nominal, "V2.T_out")
    held = fresh_noise_sigma([_held(r) for r in nominal], "V2.T_out")
    assert native == pytest.approx(0.3, rel=0.05)
    assert held == pytest.approx(native, rel=0.1)  # 5x fewer samples, same noise


def test_calibration_on_held_exports_writes_usable_noise(nominal):
    s = calibrate([_held(r) for r in nominal])
    for name in ("PI", "KF-P", "KF-T"):
        block = s.get(name, "V2")
        for key in ("sigma", "sigma_lr", "delta"):
            assert math.isfinite(getattr(block, key)) and getattr(block, key) > 0.0
    assert s.get("KF-T", "V2").sigma_t_out == pytest.approx(0.3, rel=0.1)


def test_a_constant_channel_is_an_error_naming_it(nominal):
    recs = []
    for r in nominal:
        data = r.data.copy()
        data[r.channels.index("V2.T_wall")] = 580.0
        recs.append(TestRecord(r.t, data, r.channels, r.meta))
    with pytest.raises(WorkbenchError, match="V2.T_wall"):
        calibrate(recs)


def test_filters_update_on_fresh_samples_only(nominal):
    s = calibrate(nominal)
    rec = _held(nominal[0])
    for name, every in (("KF-T", HOLD), ("KF-P", HOLD), ("PI", HOLD)):
        tr = build(name, "V2", s).run(rec)
        armed = rec.t > float(tr.info["armed_at_s"])
        st = tr.status[armed]
        # one update per acquisition of the held channel, prediction steps in between
        assert np.count_nonzero(st == Status.OK) == pytest.approx(st.size / every, rel=0.01)
        assert np.all((st == Status.OK) | (st == Status.HELD))
        assert not tr.flag.any()


def test_own_reference_and_between_test_check(nominal, make_synth):
    """A test whose orifice is 6 % more open than the archive's: PI's c and KF-P's d are
    identified in its own settled window (no alarm: the test does not change), and the
    between-test check says by how much it differs from the archive (beyond the prediction
    interval of four nominal tests: Student's t with 3 degrees of freedom)."""
    more = [make_synth(n=15_000, rate_hz=500.0, seed=s, sections=("V2",)) for s in (25, 26)]
    s = calibrate([*nominal, *more])
    assert s.get("PI", "V2").ref_tests == 4
    rec = make_synth(n=15_000, rate_hz=500.0, seed=23, sections=("V2",))
    data = rec.data.copy()
    q = rec.channels.index("V2.Q")
    data[q] *= 1.06 ** (1 / 0.875)  # c = q^0.875 / sqrt(dP) up 6 % at the same dP
    wide = TestRecord(rec.t, data, rec.channels, rec.meta)
    tr = build("PI", "V2", s).run(wide)
    assert not tr.flag.any()
    assert tr.info["reference_dev"] == pytest.approx(0.06, abs=0.005)
    assert tr.info["between_test_limit"] == pytest.approx(10.3, abs=0.1)
    assert tr.info["reference_z"] > tr.info["between_test_limit"]
    assert tr.info["between_test_outside"] == 1.0
    assert str(tr.info["between_test"]).startswith("c on V2 is 6.")
    assert "above the archive's nominal" in str(tr.info["between_test"])
    # the same test on its own nominal orifice: inside the archive's spread
    tr0 = build("PI", "V2", s).run(rec)
    assert abs(tr0.info["reference_dev"]) < 0.005
    assert tr0.info["between_test_outside"] == 0.0


def test_a_change_within_the_test_is_flagged_and_stays_flagged(nominal, make_synth):
    """A 10 % step of c at 20 s (after arming): PI flags it and keeps it flagged; the
    reference does not follow it."""
    s = calibrate(nominal)
    rec = make_synth(n=15_000, rate_hz=500.0, seed=24, sections=("V2",))
    data = rec.data.copy()
    q = rec.channels.index("V2.Q")
    late = rec.t >= 20.0
    data[q, late] *= 1.10 ** (1 / 0.875)
    tr = build("PI", "V2", s).run(TestRecord(rec.t, data, rec.channels, rec.meta))
    assert not tr.flag[~late].any()
    after = rec.t >= 21.0
    assert tr.flag[after].mean() > 0.99


def test_kft_holds_its_cusum_while_the_operating_point_moves(nominal):
    """A chamber.Pc step of 28 -> 36 bar: KF-T's CUSUM is held (WARMUP) from the first
    window that sees it to op_holdoff_s after the last, and runs again afterwards."""
    s = calibrate(nominal)
    rec = nominal[0]
    pc = np.where(rec.t < 15.0, 28e5, 36e5)
    with_pc = TestRecord(rec.t, np.vstack([rec.data, pc]), (*rec.channels, "chamber.Pc"), rec.meta)
    k = s.get("KF-T", "V2")
    tr = build("KF-T", "V2", s).run(with_pc)
    held = (rec.t >= 15.0 + k.op_window_s) & (rec.t < 15.0 + k.op_holdoff_s)
    assert np.all(tr.status[held] == Status.WARMUP)
    after = rec.t >= 15.0 + k.op_holdoff_s + k.op_window_s
    assert np.all(tr.status[after] == Status.OK)
    # without the step the same test is monitored throughout
    plain = build("KF-T", "V2", s).run(rec)
    assert np.all(plain.status[held] == Status.OK)


def test_the_bound_arms_a_branch_that_never_settles(nominal):
    """With a tolerance no estimate meets, the reference window opens settle_max_s after
    start_s and the trace says the bound armed it."""
    s = calibrate(nominal)
    s = s.with_section("KF-P", "V2", settle_tol=1e-12, settle_max_s=2.0)
    tr = build("KF-P", "V2", s).run(nominal[0])
    k, start = s.get("KF-P", "V2"), s.general.start_s
    assert tr.info["armed_by"] == "bound"
    assert tr.info["armed_at_s"] == pytest.approx(start + k.settle_max_s + k.ref_s, abs=0.01)
