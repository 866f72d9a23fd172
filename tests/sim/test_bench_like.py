"""The bench-like profile: the realistic variation plus another model structure."""

from __future__ import annotations

import numpy as np

from workbench.channels import SECTIONS
from workbench.sim import SimSpec, default_bench, simulate
from workbench.sim.profile import PROFILES, BenchLikeRanges, draw_variation

SHORT = {"duration_s": 3.0, "rate_hz": 200.0, "ignition_s": 1.0, "seed": 5}


def test_structure_is_drawn_in_its_ranges_on_top_of_the_realistic_variation():
    bench, r = default_bench(), BenchLikeRanges()
    v = draw_variation("bench-like", 5, bench)
    real = draw_variation("realistic", 5, bench)
    assert "bench-like" in PROFILES and v is not None and real is not None
    assert v.offsets == real.offsets and v.lag_s == real.lag_s and real.structure is None
    st = v.structure
    assert st is not None and st == draw_variation("bench-like", 5, bench).structure
    for s in SECTIONS:
        assert r.gas_exponent[0] <= st.gas_exponent[s] <= r.gas_exponent[1]
        assert r.water_exponent[0] <= st.water_exponent[s] <= r.water_exponent[1]
    assert all(abs(g - 1.0) <= r.gain for g in st.gain.values())
    assert set(st.delay_s) == {f"{s}.T_out" for s in SECTIONS}


def test_bench_like_differs_from_realistic_through_its_structure():
    real = simulate(SimSpec(profile="realistic", **SHORT))
    bench = simulate(SimSpec(profile="bench-like", **SHORT))
    # the same hydraulics at the operating point (exponents only act off the design point)
    assert np.allclose(real.truth["V2.P1"], bench.truth["V2.P1"], rtol=1e-6)
    assert not np.allclose(real.truth["V2.T_wall"], bench.truth["V2.T_wall"], atol=1e-3)
    assert bench.record.meta.extra["profile"] == "bench-like"
    assert set(bench.record.meta.extra["structure"]) == {"gas_exponent", "water_exponent"}


def test_bench_like_noise_is_coloured():
    spec = SimSpec(profile="bench-like", **{**SHORT, "duration_s": 6.0})
    r = simulate(spec)
    noise = r.record["V2.P2"] - r.truth["V2.P2"]
    n = noise[r.record.t > 2.0]
    n = n - n.mean()
    lag1 = float(np.corrcoef(n[:-1], n[1:])[0, 1])
    white = simulate(SimSpec(profile="realistic", **{**SHORT, "duration_s": 6.0}))
    w = (white.record["V2.P2"] - white.truth["V2.P2"])[white.record.t > 2.0]
    assert lag1 > 0.1 > abs(float(np.corrcoef(w[:-1], w[1:])[0, 1]))
