"""What ``workbench info`` reports: a campaign folder, a single test file, or a replay
recording (``.rrd``: its recordings and their properties, i.e. campaign, tests, settings and
provenance), summarised."""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from workbench.campaign import CAMPAIGN_FILE, CampaignInfo, find_campaign_of, open_campaign
from workbench.campaign import load_test as _load_test
from workbench.errors import WorkbenchError
from workbench.io.summary import TestSummary, summarise

__all__ = ["Description", "RrdDescription", "describe", "describe_rrd"]


@dataclass(frozen=True)
class Description:
    """``campaign`` is set for a campaign folder (and for a file its campaign lists)."""

    path: Path
    campaign: CampaignInfo | None
    files: tuple[str, ...]
    tests: tuple[TestSummary, ...]
    in_campaign: str = ""
    #: a single file's text channels: ``(name, its distinct values in order of appearance)``
    states: tuple[tuple[str, tuple[str, ...]], ...] = ()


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


def describe(path: str | Path, *, required: Iterable[str] = ()) -> Description:
    """Summarise a campaign folder (every test) or one test file."""
    path = Path(path)
    required = tuple(required)
    if not path.exists():
        raise WorkbenchError(path, "no such file or folder")
    if path.is_dir():
        campaign = open_campaign(path)
        summaries = tuple(
            summarise(campaign.load(e.id, required=required)) for e in campaign.entries
        )
        return Description(
            path=path,
            campaign=campaign.info,
            files=tuple(e.file for e in campaign.entries),
            tests=summaries,
        )
    record = _load_test(path, required=required)
    found = find_campaign_of(path)
    return Description(
        path=path,
        campaign=None,
        files=(path.name,),
        tests=(summarise(record),),
        in_campaign="" if found is None else f"{found[0].name} ({path.parent / CAMPAIGN_FILE})",
        states=tuple(
            (name, tuple(dict.fromkeys(v for v in values.tolist() if v)))
            for name, values in record.states.items()
        ),
    )
