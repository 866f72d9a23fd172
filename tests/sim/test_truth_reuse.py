"""Reusing the integrated truth (``reuse_truth``) gives every output bit for bit as a fresh
integration does, for any seed, and integrates once per distinct set of kernel inputs."""

from __future__ import annotations

from dataclasses import replace

import pytest

from workbench.record import Fault, OperatingPoint
from workbench.sim import default_bench, simulate
from workbench.sim import simulator as sim
from workbench.sim.simulator import clear_truth_cache, reuse_truth

from .test_ideal_hash import IDEAL_DIGEST, IDEAL_SPEC, _digest

SPEC = IDEAL_SPEC


@pytest.fixture(autouse=True)
def _empty_cache():
    clear_truth_cache()
    yield
    clear_truth_cache()


def _count_kernel_runs(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls = [0]
    kernel = sim.run_kernel

    def counted(*args):
        calls[0] += 1
        return kernel(*args)

    monkeypatch.setattr(sim, "run_kernel", counted)
    return calls


def test_reused_truth_is_bit_identical(monkeypatch: pytest.MonkeyPatch) -> None:
    other_seed = replace(SPEC, seed=8)
    fresh = _digest(simulate(other_seed))
    calls = _count_kernel_runs(monkeypatch)
    with reuse_truth():
        first = simulate(SPEC)
        first.truth.data.flags.writeable = True
        first.truth.data[:] = 0.0  # a caller writing into its copy changes nothing stored
        assert _digest(simulate(SPEC)) == IDEAL_DIGEST
        assert _digest(simulate(other_seed)) == fresh  # the seed only enters the noise
    assert calls[0] == 1


def test_other_kernel_inputs_integrate_again(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _count_kernel_runs(monkeypatch)
    with reuse_truth():
        simulate(SPEC)
        other = replace(SPEC, faults=(Fault("L3", "V2", 1.0, 0.01, 0.5),))
        assert _digest(simulate(other)) != IDEAL_DIGEST
        simulate(replace(SPEC, operating_point=OperatingPoint(30.0, 4.5)))
        simulate(replace(SPEC, profile="realistic"))  # its bench varies with the seed
        simulate(replace(SPEC, profile="realistic", seed=8))
    assert calls[0] == 5


def test_nothing_is_kept_outside_the_block(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _count_kernel_runs(monkeypatch)
    simulate(SPEC)
    with reuse_truth():
        simulate(SPEC)
    assert calls[0] == 2
    assert _digest(simulate(SPEC)) == IDEAL_DIGEST  # outside the block: integrated again
    assert calls[0] == 3


def test_the_store_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    truth, aux, _, _ = sim.integrate_truth(SPEC, default_bench())
    entry = truth.nbytes + aux.nbytes
    monkeypatch.setattr(sim, "TRUTH_CACHE_BYTES", int(2.5 * entry))
    with reuse_truth():
        for k in range(4):
            simulate(replace(SPEC, faults=(Fault("L3", "V2", 1.0, 0.01, 0.1 + 0.1 * k),)))
    assert 1 <= len(sim._TRUTH_CACHE) <= 2
    stored = sum(v[0].nbytes + v[1].nbytes for v in sim._TRUTH_CACHE.values())
    assert stored <= sim.TRUTH_CACHE_BYTES
