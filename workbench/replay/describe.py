"""What a ``.rrd`` recording written by the replay holds: its recordings, blueprint and the
recording properties (tests, settings, provenance), for ``workbench info``."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

from workbench.errors import WorkbenchError

__all__ = ["RrdDescription", "describe_rrd"]


@dataclass(frozen=True)
class RrdDescription:
    """A ``.rrd`` recording: its size [bytes], ``(application id, recording id)`` of each
    recording, whether it embeds a blueprint, and its recording properties by group
    (``campaign``, ``test_<id>``, ``settings_<label>``, ``provenance``, ``recording``)."""

    path: Path
    size_bytes: int
    recordings: tuple[tuple[str, str], ...]
    has_blueprint: bool
    properties: dict[str, dict[str, object]]

    @property
    def tests(self) -> dict[str, dict[str, object]]:
        """``test id -> properties`` of every test the recording holds."""
        return {
            str(v.get("test_id", k.removeprefix("test_"))): v
            for k, v in self.properties.items()
            if k.startswith("test_")
        }

    @property
    def settings(self) -> dict[str, dict[str, object]]:
        """``label -> {source, hash}`` of every settings run in the recording."""
        return {
            k.removeprefix("settings_"): v
            for k, v in self.properties.items()
            if k.startswith("settings_")
        }


def describe_rrd(path: str | Path) -> RrdDescription:
    """What a ``.rrd`` holds (read with ``rerun.chunk``; a damaged file is one error line)."""
    path = Path(path)
    if not path.is_file():
        raise WorkbenchError(path, "no such file")
    if path.stat().st_size == 0:
        raise WorkbenchError(path, "empty .rrd file")
    try:
        import rerun.chunk as ch

        from workbench.replay.readback import read_properties

        with warnings.catch_warnings():  # a file without footer warns before it fails
            warnings.simplefilter("ignore")
            reader = ch.RrdReader(str(path))
        recordings = tuple((r.application_id, r.recording_id) for r in reader.recordings())
        blueprint = bool(reader.blueprints())
        properties = read_properties(path)
    except Exception as e:  # rerun raises several types on damaged input
        detail = str(e).strip().splitlines()[0] if str(e).strip() else ""
        raise WorkbenchError(
            path, f"truncated or corrupt .rrd file ({type(e).__name__}: {detail[:120]})"
        ) from None
    if not recordings:
        raise WorkbenchError(path, "no recording in the .rrd file")
    return RrdDescription(path, path.stat().st_size, recordings, blueprint, properties)
