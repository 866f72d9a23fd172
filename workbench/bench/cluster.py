"""Running independent jobs serially or on Dask, with results in submission order.

``run_jobs(fn, items, workers=..., scheduler=...)``:

- ``scheduler="tcp://HOST:PORT"``: an existing Dask cluster (its workers must import
  ``workbench``);
- otherwise ``workers=0``: serial, in this process (no Dask at all);
- otherwise a :class:`distributed.LocalCluster` of ``workers`` single-threaded worker processes
  (default: one per core of this machine), started for the call and closed after it.

``fn`` must be a module-level function (it is pickled by reference) and each job pure: the
results are the same, in the same order, whichever way they run.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from workbench.errors import WorkbenchError

__all__ = ["default_workers", "check_scheduler_address", "job_runner", "run_jobs"]

T = TypeVar("T")
R = TypeVar("R")

_ADDRESS = re.compile(r"^tcp://(?P<host>[A-Za-z0-9.\-]+|\[[0-9a-fA-F:]+\]):(?P<port>\d{1,5})$")


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def check_scheduler_address(address: str) -> str:
    """Validate ``tcp://HOST:PORT``; a bad one is a :class:`WorkbenchError`."""
    m = _ADDRESS.match(address)
    if m is None or not (0 < int(m.group("port")) < 65536):
        raise WorkbenchError(None, f"--scheduler: expected tcp://HOST:PORT, got {address!r}")
    return address


def _run_serial(fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
    return [fn(item) for item in items]


def _run_on_client(client: Any, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
    # pure=False: every item is its own task even if two items compare equal.
    futures = client.map(fn, list(items), pure=False)
    return list(client.gather(futures))


@contextlib.contextmanager
def job_runner(
    *, workers: int | None = None, scheduler: str | None = None, timeout_s: float = 10.0
) -> Iterator[Callable[[Callable[[T], R], Sequence[T]], list[R]]]:
    """A ``map(fn, items) -> list`` usable several times on one cluster (see the module
    docstring); the cluster (if any) is closed when the block ends."""
    if scheduler is not None:
        check_scheduler_address(scheduler)
        from distributed import Client

        try:
            client = Client(scheduler, timeout=timeout_s)
        except (OSError, TimeoutError) as e:
            raise WorkbenchError(None, f"--scheduler {scheduler}: cannot connect ({e})") from None
        with client:
            yield lambda fn, items: _run_on_client(client, fn, items)
        return
    n_workers = default_workers() if workers is None else workers
    if n_workers < 0:
        raise WorkbenchError(None, f"--workers must be >= 0, got {n_workers}")
    if n_workers == 0:
        yield _run_serial
        return
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # loopback only
            # The scheduler's HTTP server always starts; on a free loopback port it cannot
            # collide with another cluster on this machine (8787 is the default).
            dashboard_address="127.0.0.1:0",
            silence_logs=40,  # logging.ERROR: keep the command's output readable
        ) as cluster,
        Client(cluster) as client,
    ):
        yield lambda fn, items: _run_on_client(client, fn, items)


def run_jobs(
    fn: Callable[[T], R],
    items: Sequence[T],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    timeout_s: float = 10.0,
) -> list[R]:
    """``[fn(item) for item in items]``, serially or on Dask (see the module docstring)."""
    if not items and scheduler is None:
        return []
    with job_runner(workers=workers, scheduler=scheduler, timeout_s=timeout_s) as run:
        return run(fn, items)
