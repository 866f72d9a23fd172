"""Validators for every value that enters the workbench from outside.

Numbers read from file metadata, ``campaign.toml`` or command-line options, test ids used as file
names and file paths named by a campaign all pass through these functions when they are read.
Each raises :class:`~workbench.errors.WorkbenchError` with one line naming the file (or the
option, when ``path`` is ``None``) and the key, so a bad value never travels further to become a
``ZeroDivisionError``, a NaN time stamp or a file written outside its folder.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError

__all__ = [
    "ID_PATTERN",
    "MAX_EXCERPT",
    "excerpt",
    "finite",
    "positive",
    "non_negative",
    "in_range",
    "integer",
    "strict_bool",
    "simple_id",
    "inside",
    "is_inside",
    "library_messages",
]

#: A test id is used as a file name: a letter or digit, then letters, digits, ``_ . -`` (at most
#: 64 characters in all), never ``..``.
ID_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"
_ID_RE = re.compile(ID_PATTERN)

#: Longest excerpt of a file's content quoted in an error message [characters].
MAX_EXCERPT = 40

#: Largest magnitude accepted for a time or a physical value read from a file [SI units]: far
#: beyond any firing (1e9 s is 30 years), small enough that sums and squares stay finite.
MAX_MAGNITUDE = 1e9


def excerpt(text: Any, most: int = MAX_EXCERPT, *, quoted: bool = True) -> str:
    """A short, printable, quoted excerpt of ``text`` for an error message.

    Control and non-printable characters become ``?``; longer text is cut to ``most``
    characters and marked with ``...``.
    """
    s = "".join(ch if ch.isprintable() else "?" for ch in str(text))
    s = s[:most] + ("..." if len(s) > most else "")
    return repr(s) if quoted else s


def _where(path: str | Path | None, key: str, problem: str) -> WorkbenchError:
    return WorkbenchError(path, f"{key}: {problem}")


def finite(
    value: Any, key: str, path: str | Path | None = None, *, magnitude: float = MAX_MAGNITUDE
) -> float:
    """``value`` as a float: a real number (not a boolean), finite, ``|x| <= magnitude``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        try:
            import numpy as np

            if isinstance(value, np.integer | np.floating) and not isinstance(value, np.bool_):
                value = float(value)
            else:
                raise TypeError
        except TypeError:
            raise _where(path, key, f"expected a number, got {type(value).__name__}") from None
    x = float(value)
    if not math.isfinite(x):
        raise _where(path, key, f"must be a finite number, got {x!r}")
    if abs(x) > magnitude:
        raise _where(path, key, f"{x:g} is out of range (|value| <= {magnitude:g})")
    return x


def positive(value: Any, key: str, path: str | Path | None = None, **kw: float) -> float:
    """A finite number ``> 0``."""
    x = finite(value, key, path, **kw)
    if not x > 0:
        raise _where(path, key, f"must be > 0, got {x:g}")
    return x


def non_negative(value: Any, key: str, path: str | Path | None = None, **kw: float) -> float:
    """A finite number ``>= 0``."""
    x = finite(value, key, path, **kw)
    if x < 0:
        raise _where(path, key, f"must be >= 0, got {x:g}")
    return x


def in_range(
    value: Any, key: str, low: float, high: float, path: str | Path | None = None
) -> float:
    """A finite number with ``low <= value <= high``."""
    x = finite(value, key, path, magnitude=math.inf)
    if not low <= x <= high:
        raise _where(path, key, f"{x:g} is out of range ({low:g} to {high:g})")
    return x


def integer(value: Any, key: str, low: int, high: int, path: str | Path | None = None) -> int:
    """An integer (not a boolean) with ``low <= value <= high``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise _where(path, key, f"expected an integer, got {type(value).__name__}")
    if not low <= value <= high:
        raise _where(path, key, f"{value} is out of range ({low} to {high})")
    return int(value)


def strict_bool(value: Any, key: str, path: str | Path | None = None) -> bool:
    """``True`` or ``False`` only: ``"no"``, ``0`` or ``"false"`` are errors, not truthy values."""
    if not isinstance(value, bool):
        raise _where(path, key, f"expected true or false, got {excerpt(value)}")
    return value


def simple_id(value: Any, key: str, path: str | Path | None = None) -> str:
    """A test id usable as a file name (:data:`ID_PATTERN`, no ``..``)."""
    if not isinstance(value, str):
        raise _where(path, key, f"expected a string, got {type(value).__name__}")
    if not _ID_RE.fullmatch(value) or ".." in value:
        raise _where(
            path,
            key,
            f"test id {excerpt(value)} is not a simple name (letters, digits, '_', '.', '-', "
            "starting with a letter or digit, at most 64 characters, no '..')",
        )
    return value


def is_inside(child: str | Path, parent: str | Path) -> bool:
    """Whether ``child`` is ``parent`` or lies inside it, symlinks resolved on both."""
    c = Path(os.path.realpath(child))
    p = Path(os.path.realpath(parent))
    return c == p or p in c.parents


def inside(file: str, folder: Path, key: str, path: str | Path | None = None) -> Path:
    """``folder / file`` resolved (symlinks followed); it must lie inside ``folder``."""
    if not file or "\0" in file:
        raise _where(path, key, f"file {excerpt(file)} is not a valid file name")
    target = folder / file
    if not is_inside(target, folder):
        raise _where(
            path,
            key,
            f"file {excerpt(file)} lies outside the campaign folder "
            "(set allow_external_files = true in [campaign] to allow it)",
        )
    return target


@contextlib.contextmanager
def library_messages(*loggers: logging.Handler | str) -> Iterator[list[str]]:
    """Collect what a file library says while it reads, instead of printing it raw.

    Python warnings and log records of level WARNING and above from the named loggers (or
    through the given handlers) are caught and appended to the yielded list, one line each; the
    caller turns them into its own one-line error. Nothing reaches the terminal.
    """
    said: list[str] = []

    class _Collect(logging.Filter):
        def filter(self, record: logging.LogRecord) -> bool:
            if record.levelno >= logging.WARNING:
                said.append(" ".join(record.getMessage().split()))
            return False  # never printed

    collect = _Collect()
    targets: list[logging.Filterer] = [
        logging.getLogger(x) if isinstance(x, str) else x for x in loggers
    ]
    for target in targets:
        target.addFilter(collect)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            yield said
        said.extend(" ".join(str(w.message).split()) for w in caught)
    finally:
        for target in targets:
            target.removeFilter(collect)
