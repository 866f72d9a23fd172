"""Replay: every diagnoser's results on Rerun timelines, saved as ``.rrd``.

Public API (imported lazily, so that ``import workbench`` does not load Rerun)::

    result = replay(path, settings_files=(), output=None, force=False)   # the command
    write_replay(output, source, runs, analyse)                          # the writer
    read_rrd(path), read_properties(path)                                # read-back

See ``docs/replay.md`` for the entity layout, timelines and blueprint.
"""

from __future__ import annotations

from typing import Any

__all__ = ["replay", "write_replay", "open_source", "SettingsRun", "read_rrd", "read_properties"]

_HOMES = {
    "replay": "workbench.replay.run",
    "write_replay": "workbench.replay.run",
    "open_source": "workbench.replay.run",
    "SettingsRun": "workbench.replay.run",
    "read_rrd": "workbench.replay.readback",
    "read_properties": "workbench.replay.readback",
}


def __getattr__(name: str) -> Any:
    import importlib

    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'workbench.replay' has no attribute {name!r}")
