"""User-facing errors.

Every problem with the user's input (a missing file, a corrupt file, a wrong unit, an unknown
setting) is raised as :class:`WorkbenchError`. The command line prints it as one line naming the
file and the problem and exits with code 2; no traceback is shown.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["WorkbenchError", "EXIT_BAD_INPUT"]

EXIT_BAD_INPUT = 2


class WorkbenchError(Exception):
    """A problem with the user's input, reported as ``<path>: <problem>``.

    ``path`` may be ``None`` when no file is involved (a bad command-line option, say).
    """

    def __init__(self, path: str | Path | None, problem: str) -> None:
        self.path = Path(path) if path is not None else None
        self.problem = " ".join(str(problem).split())  # always one line
        super().__init__(f"{self.path}: {self.problem}" if self.path is not None else self.problem)
