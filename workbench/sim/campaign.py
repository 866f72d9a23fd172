"""Writing simulated tests as a campaign folder (``campaign.toml`` + one file per test)."""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable
from pathlib import Path

from workbench.campaign import CAMPAIGN_FILE, CampaignInfo, TestEntry, write_campaign_toml
from workbench.errors import WorkbenchError
from workbench.io import FORMATS, write_test_file
from workbench.io.atomic import refuse_overwrite
from workbench.sim.multirate import write_multirate_tdms
from workbench.sim.params import BenchParams, default_bench
from workbench.sim.profile import REALISTIC_HELD
from workbench.sim.simulator import SimSpec, simulate

__all__ = ["simulate_campaign", "reference_tables"]

_EXT = {"mcap": ".mcap", "parquet": ".parquet", "csv": ".csv", "tdms": ".tdms", "mf4": ".mf4"}


def reference_tables(bench: BenchParams) -> dict[str, dict[str, float]]:
    """``[reference.<section>]`` tables: the simulator's true geometry and parameters."""
    return {
        b.section: {
            "volume1_m3": b.volume1_m3,
            "volume2_m3": b.volume2_m3,
            "wave_speed_m_s": b.wave_speed_m_s,
            "density_kg_m3": bench.water.density_kg_m3,
            "c0": b.c_orifice,
            "q_nom_kg_s": b.q_nom_kg_s,
        }
        for b in bench.branches
    }


def simulate_campaign(
    out_dir: str | Path,
    name: str,
    specs: Iterable[SimSpec],
    fmt: str = "mcap",
    *,
    force: bool = False,
    description: str = "",
    date: dt.date | None = None,
    bench: BenchParams | None = None,
) -> Path:
    """Simulate ``specs`` and write the campaign folder ``out_dir``; returns its ``campaign.toml``.

    Files are ``<test_id>.<fmt>`` (a ``realistic-held`` test in TDMS is written natively
    multi-rate, :mod:`workbench.sim.multirate`); ground truth, operating points and seeds go into
    ``campaign.toml`` (fault onsets in file time). Existing files are refused unless ``force``.
    """
    out = Path(out_dir)
    if fmt not in FORMATS or fmt not in _EXT:
        raise WorkbenchError(out, f"unknown format {fmt!r} (known: {', '.join(_EXT)})")
    specs = tuple(specs)
    ids = [s.test_id for s in specs]
    if len(set(ids)) != len(ids):
        raise WorkbenchError(out, "two simulated tests share a test id")
    if out.exists() and not out.is_dir():
        raise WorkbenchError(out, "exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    toml_path = out / CAMPAIGN_FILE
    refuse_overwrite(toml_path, force)
    for s in specs:
        refuse_overwrite(out / f"{s.test_id}{_EXT[fmt]}", force)
    bench = bench or default_bench()
    entries = []
    for s in specs:
        result = simulate(s if s.campaign == name else _renamed(s, name), bench)
        file_name = f"{s.test_id}{_EXT[fmt]}"
        if fmt == "tdms" and s.profile == REALISTIC_HELD:
            write_multirate_tdms(result.record, out / file_name)  # natively multi-rate
        else:
            write_test_file(result.record, out / file_name)
        entries.append(
            TestEntry.from_meta(
                result.record.meta, file_name, description=_description(s), seed=s.seed
            )
        )
    info = CampaignInfo(
        name=name,
        bench="MASCOTTE",
        date=date,
        description=description,
        generator="workbench simulate (workbench.sim)",
        reference=reference_tables(bench),
        tests=tuple(entries),
    )
    return write_campaign_toml(info, toml_path)


def _description(spec: SimSpec) -> str:
    """The test's description in ``campaign.toml``, naming its profile and artefacts."""
    parts = [spec.description] if spec.description else []
    if spec.artefacts:
        parts.append(f"artefacts: {', '.join(spec.artefacts)}")
    return "; ".join(parts)


def _renamed(spec: SimSpec, campaign: str) -> SimSpec:
    from dataclasses import replace

    return replace(spec, campaign=campaign)
