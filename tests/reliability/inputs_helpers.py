"""Helpers of the bad-input tests: a small campaign written by the workbench, and one check that
a command refused its input properly (one line, exit 2, inputs unchanged, nothing left)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from workbench.campaign import CampaignInfo, TestEntry, write_campaign_toml
from workbench.cli.main import app
from workbench.io import write_test_file
from workbench.record import Fault, OperatingPoint, TestMeta, TestRecord


def small_record(channels: tuple[str, ...] = ("V2.P1", "V2.P2", "V2.Q"), n: int = 50) -> TestRecord:
    """A 0.5 s test at 100 Hz with random data around the nominal values."""
    rng = np.random.default_rng(3)
    t = np.arange(n) / 100.0
    base = {"V2.P1": 45e5, "V2.P2": 30e5, "V2.Q": 1.2}
    data = np.vstack([base.get(c, 1.0) * (1 + 0.001 * rng.standard_normal(n)) for c in channels])
    meta = TestMeta(
        campaign="demo",
        test_id="T01",
        ignition_s=0.1,
        nominal=False,
        operating_point=OperatingPoint(30.0, 4.5),
        faults=(Fault("L3", "V2", 0.2, 0.01, 0.5),),
    )
    return TestRecord(t, data, channels, meta)


def make_campaign(folder: Path, fmt: str = "mcap", n_tests: int = 2) -> Path:
    """A campaign of ``n_tests`` small tests in ``folder`` (created)."""
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for k in range(n_tests):
        test_id = f"T{k + 1:02d}"
        record = small_record().with_meta(test_id=test_id)
        write_test_file(record, folder / f"{test_id}.{fmt}")
        entries.append(TestEntry.from_meta(record.meta, f"{test_id}.{fmt}"))
    write_campaign_toml(CampaignInfo(name="demo", tests=tuple(entries)), folder / "campaign.toml")
    return folder


def snapshot(root: Path) -> dict[str, str]:
    """sha256 of every file under ``root`` (symlinks by their target's content)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def assert_refused(root: Path, args: list[str], *fragments: str) -> str:
    """Run ``workbench ARGS`` in-process; it must exit 2 with one line on stderr holding every
    fragment, leave every file under ``root`` unchanged and create none. Returns the line."""
    before = snapshot(root)
    result = CliRunner().invoke(app, [str(a) for a in args])
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert len(lines) == 1 and lines[0].startswith("workbench: error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert snapshot(root) == before, "an input was modified, or a file was left behind"
    return lines[0]


def edit_toml(path: Path, old: str, new: str) -> None:
    """Replace ``old`` (present once) by ``new`` in a TOML file."""
    text = path.read_text(encoding="utf-8")
    assert text.count(old) == 1, (old, text)
    path.write_text(text.replace(old, new), encoding="utf-8")
