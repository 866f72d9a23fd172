"""DP: the pressure drop against the orifice law with the measured flow (opt-in)."""

from __future__ import annotations

import numpy as np

from workbench.diag import Status, calibrate, default_settings, load_settings, run_diagnosers
from workbench.record import TestRecord


def _with_settings(make_synth):
    nominal = make_synth(seed=21)
    return calibrate([nominal], base=default_settings(diagnosers=["PI", "KF-P", "DP"]))


def test_opt_in_not_in_the_default_set(tmp_path, make_synth):
    assert "DP" not in default_settings().diagnosers
    rec = make_synth(n=3000)
    assert "DP" not in {tr.diagnoser for tr in run_diagnosers(rec)}
    path = tmp_path / "s.toml"
    path.write_text("[DP.V2]\npersist_s = 0.01\n")
    s = load_settings(path)  # the table enables it, every branch from its defaults
    keys = [tr.key for tr in run_diagnosers(rec, s) if tr.diagnoser == "DP"]
    assert keys == ["DP/M", "DP/V1", "DP/V2", "DP/V3", "DP/T"]
    assert s.get("DP", "V2").persist_s == 0.01


def test_residual_is_the_orifice_law_and_quiet_on_nominal(make_synth):
    s = _with_settings(make_synth)
    rec = make_synth(seed=22)
    (tr,) = run_diagnosers(rec, s, sections=["V2"], diagnosers=["DP"])
    q, dp = rec["V2.Q"], rec["V2.P1"] - rec["V2.P2"]
    c = s.get("DP", "V2").c
    np.testing.assert_allclose(tr.estimate, (q / (c * q**0.125)) ** 2, rtol=1e-12)
    np.testing.assert_allclose(tr.residual, dp - tr.estimate, rtol=1e-9, atol=1e-6)
    # calibrated: c is the orifice law's c of the synthetic branch, the residual centred
    assert abs(c / (1.2**0.875 / np.sqrt(15e5)) - 1.0) < 2e-3
    armed = rec.t >= s.general.start_s
    assert abs(np.mean(tr.residual[armed])) < 0.1 * s.get("DP", "V2").sigma
    assert not tr.flag.any()


def test_obstruction_is_flagged_soon_after_onset(make_synth):
    """The orifice closes by 2 % at t = 10 s (c falls, the drop for the same flow rises)."""
    s = _with_settings(make_synth)
    rec = make_synth(seed=23)
    data = rec.data.copy()
    j = rec.channels.index("V2.P2")
    after = rec.t >= 10.0
    data[j, after] -= 15e5 * (1.0 / 0.98**2 - 1.0)  # dp = dp0 (c0 / c)^2
    (tr,) = run_diagnosers(
        TestRecord(rec.t, data, rec.channels, rec.meta), s, sections=["V2"], diagnosers=["DP"]
    )
    assert not tr.flag[~after].any()
    first = tr.first_alarm_s
    assert first is not None and 10.0 <= first < 10.2
    held = (rec.t >= 11.0) & (tr.status != Status.WARMUP)  # disarmed before the test's end
    assert held.sum() > 5000 and tr.flag[held].all()
