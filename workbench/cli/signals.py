"""SIGINT (Ctrl-C) and SIGTERM: one line on standard error, exit 130 / 143, nothing left behind.

:func:`install` makes both signals raise :class:`Interrupted` (a :class:`KeyboardInterrupt`) in
the main thread, so every ``finally`` block and context manager runs on the way out: temporary
outputs are removed, Dask clusters closed, child processes (the ``rerun`` web server) stopped.
The command line then prints ``workbench: interrupted (SIGINT)`` or ``workbench: terminated
(SIGTERM)`` and exits with ``128 + signal number``, without a traceback.

A second signal while that cleanup runs is ignored (it would cut the cleanup short and leave
temporaries behind). Libraries that install their own handlers for the length of a call are told
not to: pyarrow's would swallow Ctrl-C while it parses a CSV file and let the command complete;
without it the signal is handled as soon as pyarrow returns.
"""

from __future__ import annotations

import signal
from types import FrameType

__all__ = [
    "Interrupted",
    "install",
    "received",
    "raise_if_received",
    "quiet_library_handlers",
    "exit_code",
    "describe",
]

_HANDLED = (signal.SIGINT, signal.SIGTERM)
_received: int | None = None


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread by SIGINT or SIGTERM; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _handler(signum: int, frame: FrameType | None) -> None:
    global _received
    if _received is not None:
        return  # cleanup of the first one is under way
    _received = signum
    raise Interrupted(signum)


def install() -> None:
    """Route SIGINT and SIGTERM to :class:`Interrupted` (call once, from the main thread)."""
    global _received
    _received = None
    for signum in _HANDLED:
        signal.signal(signum, _handler)


def received() -> int | None:
    """The signal received since :func:`install`, if any."""
    return _received


def raise_if_received() -> None:
    """Raise :class:`Interrupted` again for a signal that a callee caught and handled as the
    end of its work (the web server stops on Ctrl-C and returns normally)."""
    if _received is not None:
        raise Interrupted(_received)


def quiet_library_handlers() -> None:
    """Stop pyarrow from replacing the handlers while it reads (it would eat Ctrl-C)."""
    import pyarrow

    pyarrow.enable_signal_handlers(False)


def exit_code(signum: int) -> int:
    """The shell's convention: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


def describe(signum: int) -> str:
    """``interrupted (SIGINT)`` / ``terminated (SIGTERM)``."""
    name = signal.Signals(signum).name
    return f"terminated ({name})" if signum == signal.SIGTERM else f"interrupted ({name})"
