"""What calibration says it can detect: the CUSUM delay, the smallest failure detected, the
lambda bound, and the figures checked against a simulated failure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.diag import calibrate, run_diagnosers
from workbench.diag.capability import (
    LAMBDA_PER_HZ,
    capability,
    capability_lines,
    cusum_delay,
    design_warning,
    redline_notes,
    smallest_detected,
)


@pytest.mark.parametrize("shift", [1.5, 2.0, 5.0])
def test_cusum_delay_is_the_textbook_run_length(shift):
    rate, delta, lam = 1000.0, 1.0, 20.0
    dr = np.full(5000, shift)
    # S grows by (shift - delta) per sample and alarms once above lambda delta
    n = math.floor(lam * delta / (shift - delta)) + 1
    assert cusum_delay(dr, rate, delta, lam, 0.0, 1.0) == pytest.approx(n / rate)
    # held 0.1 s more before the flag
    assert cusum_delay(dr, rate, delta, lam, 0.1, 1.0) == pytest.approx((n + 100) / rate)
    # a negative shift alarms the other sum just as fast
    assert cusum_delay(-dr, rate, delta, lam, 0.0, 1.0) == pytest.approx(n / rate)


def test_no_detection_at_or_below_delta():
    assert math.isinf(cusum_delay(np.full(5000, 1.0), 1000.0, 1.0, 2.0, 0.0, 1.0))


def test_smallest_detected_bisects_a_monotone_delay():
    # a residual shift proportional to the intensity: 10 delta at 100 %
    def delay(i: float) -> float:
        return cusum_delay(np.full(20000, 10.0), 1000.0, 1.0, 2000.0, 0.0, i)

    # within 1 s: lambda delta / ((10 i - 1) 1000) <= 1  =>  i >= 0.3
    assert smallest_detected(delay, 1.0) == pytest.approx(0.3, abs=0.006)
    assert smallest_detected(delay, 10.0) == pytest.approx(0.12, abs=0.006)
    assert smallest_detected(delay, 0.01) is None  # not even 100 % within 10 ms


def test_lambda_bound():
    rate, sigma = 500.0, 2.0
    bound = LAMBDA_PER_HZ * rate * sigma / sigma
    assert design_warning("PI/V1", 0.99 * bound, sigma, sigma, rate) is None
    text = design_warning("PI/V1", 3e7, sigma, sigma, rate)
    assert text is not None and text.startswith("PI/V1 is effectively disabled: lambda = 3e+07")


@pytest.fixture(scope="module")
def report(sim_nominal, sim_settings):
    disabled = sim_settings.with_section("PI", "V3", lambda_=1e9)
    return capability(disabled, sim_nominal[:2], calibrate_on=calibrate)


def test_report_figures(report):
    caps = {c.key: c for c in report}
    assert {"PI/V2", "KF-P/V2", "KF-T/V2", "redline/V2"} <= set(caps)
    for key in ("PI/V2", "KF-P/V2", "redline/V2"):
        within_1s, within_10s = caps[key].smallest["L3"]
        assert within_1s is not None and within_10s is not None, key
        assert 0.0 < within_10s <= within_1s <= 0.5, key  # more time, smaller leak
        assert caps[key].warnings == ()
    for c in report:
        assert c.false_alarms_in_sample == 0.0
        assert np.isfinite(c.false_alarms_loo)
    lines = capability_lines(report)
    assert any(line.startswith("KF-P/V2") and "L3 >= " in line for line in lines)
    warned = [w for w in lines if w.startswith("warning: PI/V3 is effectively disabled")]
    assert len(warned) == 2  # lambda beyond the bound, and a 50 % leak not seen in 10 s
    assert caps["PI/V3"].smallest["L3"] == (None, None)


def test_report_holds_on_a_simulated_leak(report, sim_settings):
    """A leak twice the smallest said to be detected within 1 s is flagged within about 1 s
    by KF-P on V2, noise included."""
    from workbench.record import Fault
    from workbench.sim import SimSpec, simulate

    i1 = dict((c.key, c) for c in report)["KF-P/V2"].smallest["L3"][0]
    intensity = min(2.0 * i1, 0.5)
    fault = Fault("L3", "V2", 12.0, 0.01, intensity)
    rec = simulate(SimSpec(test_id="F", duration_s=20.0, seed=77, faults=(fault,))).record
    tr = {t.key: t for t in run_diagnosers(rec, sim_settings, sections=["V2"])}["KF-P/V2"]
    assert tr.first_alarm_s is not None
    assert 12.0 <= tr.first_alarm_s <= 12.0 + 1.5


def test_redline_notes_say_what_was_left_out(sim_settings):
    # two nominal tests at one operating point: Pc and MR cannot be identified
    notes = redline_notes(sim_settings, 2)
    assert any(n.startswith("redline/V2: Pc left out") for n in notes)


def test_calibrate_command_prints_and_writes_the_capability(tmp_path):
    from typer.testing import CliRunner

    from workbench.cli.main import app
    from workbench.diag import load_settings
    from workbench.diag.settings import header_lines
    from workbench.sim import SimSpec, simulate_campaign

    folder = tmp_path / "camp"
    specs = [SimSpec(test_id=f"N{i}", duration_s=12.0, rate_hz=500.0, seed=i) for i in (1, 2)]
    simulate_campaign(folder, "small", specs)
    out = tmp_path / "s.toml"
    r = CliRunner().invoke(app, ["calibrate", str(folder), "-o", str(out), "--in-sample-only"])
    assert r.exit_code == 0, r.output
    assert any(line.startswith("KF-P/V2") and "L3 >= " in line for line in r.output.splitlines())
    assert "note: redline/V2: Pc left out" in r.output
    header = header_lines(out.read_text())
    assert header[1] == f"campaign: small ({folder})"
    assert header[2] == "nominal tests used: N1, N2"
    assert any(h.startswith("capability: KF-P/V2") and "(LOO n/a)" in h for h in header)
    assert load_settings(out).get("KF-P", "V2").lambda_ > 0.0
