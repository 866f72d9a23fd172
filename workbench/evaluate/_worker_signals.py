"""Dask worker preload: the worker process ignores SIGINT (the command that started the cluster
handles Ctrl-C and closes the cluster). Workers started with the cluster already inherit the
ignored SIGINT; this covers those a nanny restarts later (after a crash), from the moment the
worker is set up."""

from __future__ import annotations

import contextlib
import signal
from typing import Any


def dask_setup(worker: Any) -> None:
    """Called by distributed in each worker process at start-up."""
    with contextlib.suppress(ValueError):  # signal.signal works only from the main thread
        signal.signal(signal.SIGINT, signal.SIG_IGN)
