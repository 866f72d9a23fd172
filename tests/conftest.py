"""Fixtures shared by every test folder."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


@pytest.fixture(scope="session")
def dask_address() -> Iterator[str]:
    """One real local Dask cluster of two worker processes, started once for the session (a
    start costs 2-8 s on 2 cores, and each worker's first job its imports): the tests of the
    Dask path send their jobs to it with ``scheduler=``. The path that starts a cluster itself
    (``workers=2``) keeps its own tests (``tests/evaluate/test_cluster.py``)."""
    from workbench.evaluate.cluster import local_cluster

    with local_cluster(2) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="session", autouse=True)
def _kernels_compiled() -> None:
    """The pipeline's kernels compiled before any test (a fresh clone compiles them once, about
    half a minute, and commands then say so on stderr: compiled here, no test sees that)."""
    from workbench.diag.warmup import ensure_compiled

    ensure_compiled(lambda text: None)
