"""Entity paths of a replay recording (see ``docs/replay.md``).

One recording holds a whole campaign; every test is a subtree named after its id, so that all
tests share the ``test_time`` axis (aligned on ignition) and can be overlaid::

    /<test>/meas/<section>/<signal>                   measured channel, SI units
    /<test>/truth/<section>                           ground-truth / annotated fault lane
    /<test>/<label>/<section>/<diagnoser>/estimate    estimate (±σ band where it has a variance)
    /<test>/<label>/<section>/<diagnoser>/residual    residual
    /<test>/<label>/<section>/<diagnoser>/cusum/s     CUSUM S1 and S2 (two series)
    /<test>/<label>/<section>/<diagnoser>/cusum/threshold   lambda * delta (two points)
    /<test>/<label>/<section>/<diagnoser>/flag        flag as a state lane (transitions only)
    /<test>/<label>/events                            alarm text-log events

``<label>`` names the diagnoser settings (``A``, and ``B`` when two are compared).
"""

from __future__ import annotations

import re

__all__ = [
    "part",
    "test_root",
    "meas_path",
    "truth_path",
    "settings_root",
    "diag_root",
    "estimate_path",
    "residual_path",
    "cusum_path",
    "threshold_path",
    "flag_path",
    "events_path",
    "channel_parts",
]

_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]")


def part(name: str) -> str:
    """One entity-path part: letters, digits, ``_`` and ``-`` kept, anything else becomes ``_``."""
    cleaned = _UNSAFE.sub("_", name.strip())
    return cleaned or "_"


def channel_parts(channel: str) -> tuple[str, str]:
    """``"V2.P1"`` -> ``("V2", "P1")``; a name without a dot goes under ``other``."""
    group, dot, signal = channel.partition(".")
    if not dot:
        return "other", part(channel)
    return part(group), part(signal)


def test_root(test_id: str) -> str:
    return f"/{part(test_id)}"


def meas_path(test_id: str, channel: str) -> str:
    group, signal = channel_parts(channel)
    return f"{test_root(test_id)}/meas/{group}/{signal}"


def truth_path(test_id: str, section: str) -> str:
    return f"{test_root(test_id)}/truth/{part(section)}"


def settings_root(test_id: str, label: str) -> str:
    return f"{test_root(test_id)}/{part(label)}"


def diag_root(test_id: str, label: str, section: str, diagnoser: str) -> str:
    return f"{settings_root(test_id, label)}/{part(section)}/{part(diagnoser)}"


def estimate_path(test_id: str, label: str, section: str, diagnoser: str) -> str:
    return f"{diag_root(test_id, label, section, diagnoser)}/estimate"


def residual_path(test_id: str, label: str, section: str, diagnoser: str) -> str:
    return f"{diag_root(test_id, label, section, diagnoser)}/residual"


def cusum_path(test_id: str, label: str, section: str, diagnoser: str) -> str:
    return f"{diag_root(test_id, label, section, diagnoser)}/cusum/s"


def threshold_path(test_id: str, label: str, section: str, diagnoser: str) -> str:
    return f"{diag_root(test_id, label, section, diagnoser)}/cusum/threshold"


def flag_path(test_id: str, label: str, section: str, diagnoser: str) -> str:
    return f"{diag_root(test_id, label, section, diagnoser)}/flag"


def events_path(test_id: str, label: str) -> str:
    return f"{settings_root(test_id, label)}/events"
