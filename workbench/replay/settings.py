"""The call that runs the diagnosers of a replay (which settings it uses is decided by
:func:`workbench.sources.settings_runs`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from workbench.diag.base import Trace
from workbench.record import TestRecord

__all__ = ["diagnose"]


def diagnose(record: TestRecord, settings: Any, sections: Sequence[str]) -> list[Trace]:
    """Every diagnoser on each branch of ``sections``."""
    from workbench import diag

    return list(diag.run_diagnosers(record, settings, sections=sections))
