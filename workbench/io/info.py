"""What ``workbench info`` reports: a campaign folder, a single test file, or a replay
recording (``.rrd``: its recordings and their properties, i.e. campaign, tests, settings and
provenance), summarised."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from workbench.campaign import CAMPAIGN_FILE, CampaignInfo, find_campaign_of, open_campaign
from workbench.campaign import load_test as _load_test
from workbench.errors import WorkbenchError
from workbench.io.summary import TestSummary, summarise
from workbench.record import TestRecord

__all__ = ["Description", "describe"]


@dataclass(frozen=True)
class Description:
    """``campaign`` is set for a campaign folder (and for a file its campaign lists)."""

    path: Path
    campaign: CampaignInfo | None
    files: tuple[str, ...]
    tests: tuple[TestSummary, ...]
    in_campaign: str = ""
    rates_hz: tuple[dict[str, float], ...] = ()  # per test: channel -> effective rate [Hz]
    #: a single file's text channels: ``(name, its distinct values in order of appearance)``
    states: tuple[tuple[str, tuple[str, ...]], ...] = ()


def describe(path: str | Path, *, required: Iterable[str] = ()) -> Description:
    """Summarise a campaign folder (every test) or one test file."""
    path = Path(path)
    required = tuple(required)
    if not path.exists():
        raise WorkbenchError(path, "no such file or folder")
    if path.is_dir():
        campaign = open_campaign(path)
        records = [campaign.load(e.id, required=required) for e in campaign.entries]
        return Description(
            path=path,
            campaign=campaign.info,
            files=tuple(e.file for e in campaign.entries),
            tests=tuple(summarise(r) for r in records),
            rates_hz=tuple(_rates(r) for r in records),
        )
    record = _load_test(path, required=required)
    found = find_campaign_of(path)
    return Description(
        path=path,
        campaign=None,
        files=(path.name,),
        tests=(summarise(record),),
        rates_hz=(_rates(record),),
        in_campaign="" if found is None else f"{found[0].name} ({path.parent / CAMPAIGN_FILE})",
        states=tuple(
            (name, tuple(dict.fromkeys(v for v in values.tolist() if v)))
            for name, values in record.states.items()
        ),
    )


def _rates(record: TestRecord) -> dict[str, float]:
    from workbench.rates import channel_rates

    return {name: r.rate_hz for name, r in channel_rates(record).items()}
