"""Dask plumbing on a trivial pure job: same results, same order, as a serial run."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.evaluate import cluster as cluster_module
from workbench.evaluate.cluster import (
    FETCH_S,
    NO_WORKER_S,
    WORKER_DEATHS,
    check_scheduler_address,
    default_workers,
    job_runner,
    run_jobs,
    worth_a_cluster,
)

ROOT = Path(__file__).resolve().parents[2]

# No cloudpickle registration here: the worker processes cannot import this test module (pytest's
# importlib mode, the `pytest` console script), and run_jobs must ship it by value on its own.


def seeded_job(seed: int) -> tuple[int, float]:
    """A pure job: a seeded random walk's final value (slow enough to interleave on workers)."""
    rng = np.random.default_rng(seed)
    return seed, float(np.cumsum(rng.standard_normal(20_000))[-1])


def failing_job(seed: int) -> int:
    """Raises for seed 2."""
    if seed == 2:
        raise ValueError(f"seed {seed} is cursed")
    return seed


def crashing_job(seed: int) -> int:
    """Kills the worker process running it for seed 1 (as a segfault or the OOM killer would)."""
    if seed == 1:
        os._exit(3)
    return seed


def identity_job(item: object) -> object:
    return item


@pytest.fixture(scope="module")
def cluster_address(dask_address: str) -> str:
    """One real two-process cluster shared by the failure tests (the session's)."""
    return dask_address


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs CPU affinity (Linux)")
def test_default_workers_is_the_core_count() -> None:
    """One worker per core the process may run on: a child pinned to one core gets 1, an
    unpinned one the size of its affinity set (not ``os.cpu_count()`` of the machine)."""
    code = "from workbench.evaluate.cluster import default_workers; print(default_workers())"
    cores = sorted(os.sched_getaffinity(0))

    def workers(pin: set[int] | None) -> int:
        def limit() -> None:
            if pin is not None:
                os.sched_setaffinity(0, pin)

        out = subprocess.run(
            [sys.executable, "-c", code], preexec_fn=limit, capture_output=True, text=True,
            check=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
        )  # fmt: skip
        return int(out.stdout.strip())

    assert workers({cores[0]}) == 1
    assert workers(None) == len(cores) == default_workers()


def test_serial_run_keeps_order() -> None:
    out = run_jobs(seeded_job, [3, 1, 2], workers=0)
    assert [s for s, _ in out] == [3, 1, 2]


def test_local_cluster_matches_serial() -> None:
    seeds = list(range(12))[::-1]
    serial = run_jobs(seeded_job, seeds, workers=0)
    dask = run_jobs(seeded_job, seeds, workers=2)
    assert dask == serial


def test_existing_scheduler_matches_serial() -> None:
    from distributed import LocalCluster

    seeds = [5, 7, 5]  # equal items are still separate tasks
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        out = run_jobs(seeded_job, seeds, scheduler=cluster.scheduler_address)
    assert out == run_jobs(seeded_job, seeds, workers=0)


@pytest.mark.parametrize("address", ["localhost:8786", "tcp://host", "tcp://h:99999", "http://a:1"])
def test_bad_scheduler_address(address: str) -> None:
    with pytest.raises(WorkbenchError, match="expected tcp://HOST:PORT"):
        check_scheduler_address(address)


def test_unreachable_scheduler_is_one_line_error() -> None:
    with pytest.raises(WorkbenchError, match="cannot connect"):
        run_jobs(seeded_job, [1], scheduler="tcp://127.0.0.1:1", timeout_s=1.0)


def test_negative_workers() -> None:
    with pytest.raises(WorkbenchError, match="--workers must be >= 0"):
        run_jobs(seeded_job, [1], workers=-1)


def test_job_that_raises_names_the_job(cluster_address: str) -> None:
    with pytest.raises(WorkbenchError, match=r"job 3/4 failing_job\(2\) raised ValueError: seed 2"):
        run_jobs(failing_job, [0, 1, 2, 3], scheduler=cluster_address)


def test_job_the_workers_cannot_import(
    cluster_address: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A class importable here only (its module's folder is on this process's sys.path, not on
    # the already running workers'): the item travels by reference and cannot be loaded there.
    (tmp_path / "wb_client_only.py").write_text("class Point:\n    x = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import wb_client_only  # type: ignore[import-not-found]

    monkeypatch.delitem(sys.modules, "wb_client_only")  # at teardown
    sys.modules["wb_client_only"] = wb_client_only
    t0 = time.monotonic()
    with pytest.raises(WorkbenchError, match=r"job 1/1 identity_job\(.*cannot be loaded.*"
                       r"No module named 'wb_client_only'"):  # fmt: skip
        run_jobs(identity_job, [wb_client_only.Point()], scheduler=cluster_address)
    assert time.monotonic() - t0 < 30


def test_job_that_kills_its_worker_ends_with_an_error(cluster_address: str) -> None:
    t0 = time.monotonic()
    with pytest.raises(WorkbenchError, match=rf"job 2/3 crashing_job\(1\) killed its worker "
                       rf"process {WORKER_DEATHS} times"):  # fmt: skip
        run_jobs(crashing_job, [0, 1, 2], scheduler=cluster_address)
    # ended by the death count (about 2 s idle), not by any of run_jobs's deadlines expiring;
    # not a fixed wall time, which a loaded machine can exceed (the workers restart meanwhile)
    assert time.monotonic() - t0 < min(NO_WORKER_S, FETCH_S)
    # the cluster has recovered (fresh workers) and runs the next jobs
    assert run_jobs(failing_job, [0, 1], scheduler=cluster_address) == [0, 1]


# ---------------------------------------------------------------- workers chosen by size


def test_the_size_rule() -> None:
    # 2 workers halve the work ahead; the saving must exceed DASK_WORTH x the start-up
    start = cluster_module.CLUSTER_START_S
    worth = cluster_module.DASK_WORTH
    break_even = 2 * worth * start  # serial seconds ahead, no warm-up
    assert not worth_a_cluster(0.9 * break_even, 0.0, 2)
    assert worth_a_cluster(1.1 * break_even, 0.0, 2)
    assert not worth_a_cluster(1.1 * break_even, start, 2)  # each worker's warm-up counts
    assert worth_a_cluster(1.1 * break_even, -1.0, 2)  # a first job faster than the next
    assert not worth_a_cluster(1e9, 0.0, 1)  # one core: a cluster cannot save anything


@pytest.fixture
def clusters_started(monkeypatch: pytest.MonkeyPatch, dask_address: str) -> Iterator[list[int]]:
    """The local clusters ``workers=None`` starts, counted; the session's cluster stands in."""
    started: list[int] = []

    @contextlib.contextmanager
    def fake_local_cluster(n_workers: int) -> Iterator[str]:
        started.append(n_workers)
        yield dask_address  # distributed.Client takes an address as well as a cluster

    monkeypatch.setattr(cluster_module, "local_cluster", fake_local_cluster)
    monkeypatch.setattr(cluster_module, "default_workers", lambda: 2)
    yield started


def test_by_default_short_work_runs_here(clusters_started: list[int]) -> None:
    seeds = list(range(12))[::-1]
    seen: list[tuple[int, int]] = []
    out = run_jobs(seeded_job, seeds, progress=lambda d, n: seen.append((d, n)))
    assert out == run_jobs(seeded_job, seeds, workers=0)
    assert clusters_started == []  # milliseconds of work: no cluster
    assert seen == [(k, 12) for k in range(13)]


def test_by_default_long_work_moves_to_a_cluster(
    clusters_started: list[int], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(cluster_module, "worth_a_cluster", lambda *args: True)  # any work
    seeds = list(range(12))[::-1]
    seen: list[tuple[int, int]] = []
    with job_runner(progress=lambda d, n: seen.append((d, n))) as run:
        assert run(seeded_job, seeds) == run_jobs(seeded_job, seeds, workers=0)
        assert clusters_started == [2]  # two jobs timed here, the ten others on the cluster
        assert run(seeded_job, [4, 5]) == run_jobs(seeded_job, [4, 5], workers=0)
    assert clusters_started == [2]  # started once, kept for the block's later calls
    done = [d for d, n in seen if n == 12]
    assert done[0] == 0 and done[-1] == 12 and done == sorted(done)
    # a job that fails on the cluster is named by its place in the whole list
    with pytest.raises(WorkbenchError, match=r"job 3/4 failing_job\(2\) raised ValueError"):
        run_jobs(failing_job, [0, 1, 2, 3])
