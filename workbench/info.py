"""What ``workbench info`` reports: a campaign folder, a single test file, or a replay
recording (``.rrd``: its recordings and their properties, i.e. campaign, tests, settings and
provenance), summarised."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from workbench.campaign import CAMPAIGN_FILE, CampaignInfo
from workbench.io.summary import TestSummary, summarise
from workbench.record import TestRecord
from workbench.sources import open_source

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
    source = open_source(path)
    required = tuple(required)
    records = [t.load(required=required) for t in source.tests]
    if source.folder:
        return Description(
            path=source.path,
            campaign=source.campaign.info if source.campaign is not None else None,
            files=tuple(t.listed for t in source.tests),
            tests=tuple(summarise(r) for r in records),
            rates_hz=tuple(_rates(r) for r in records),
        )
    (record,) = records
    camp = source.campaign
    return Description(
        path=source.path,
        campaign=None,
        files=(source.path.name,),
        tests=(summarise(record),),
        rates_hz=(_rates(record),),
        in_campaign="" if camp is None else f"{camp.name} ({source.path.parent / CAMPAIGN_FILE})",
        states=tuple(
            (name, tuple(dict.fromkeys(v for v in values.tolist() if v)))
            for name, values in record.states.items()
        ),
    )


def _rates(record: TestRecord) -> dict[str, float]:
    from workbench.rates import channel_rates

    return {name: r.rate_hz for name, r in channel_rates(record).items()}
