"""Rich tables for ``workbench info`` (formatting only; the numbers come from the library)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from rich.console import Console
from rich.table import Table

from workbench.info import Description
from workbench.io.summary import ChannelSummary, TestSummary, describe_fault, merge_channels
from workbench.units import to_display

if TYPE_CHECKING:
    from workbench.replay.describe import RrdDescription


def _nominal(value: bool | None) -> str:
    return {True: "yes", False: "no", None: "unknown"}[value]


#: Decimals of a channel's range per display unit (about its sensor's resolution).
_DECIMALS = {"bar": 3, "°C": 2, "g/s": 1, "kg/s": 4, "s": 3}


def _num(x: float, unit: str = "") -> str:
    from workbench.cli.tables import num

    if unit in _DECIMALS and not math.isnan(x):
        return f"{x:.{_DECIMALS[unit]}f}"
    return num(x)


def _shown(unit: str, lo: float, hi: float) -> tuple[str, float, float]:
    """(display unit, min, max): a range in the unit a bench engineer reads (bar, °C, g/s)."""
    import numpy as np

    values, label = to_display(unit or None, np.array([lo, hi]))
    return label or unit, float(values[0]), float(values[1])


def _channels_table(
    title: str, channels: tuple[ChannelSummary, ...], rates: tuple[dict[str, float], ...] = ()
) -> Table:
    table = Table(title=title, title_justify="left")
    for name, justify in (
        ("channel", "left"),
        ("unit", "left"),
        ("min", "right"),
        ("max", "right"),
        ("missing %", "right"),
        ("rate Hz", "right"),
    ):
        table.add_column(name, justify=justify, no_wrap=True)  # type: ignore[arg-type]
    for c in channels:
        seen = sorted({f"{r[c.name]:.4g}" for r in rates if c.name in r}, key=float)
        rate = "-" if not seen else seen[0] if len(seen) == 1 else f"{seen[0]}-{seen[-1]}"
        unit, lo, hi = _shown(c.unit, c.min, c.max)
        low, high = _num(lo, unit), _num(hi, unit)
        table.add_row(c.name, unit or "-", low, high, f"{c.missing_pct:.2f}", rate)
    return table


def _truth(s: TestSummary) -> str:
    return "; ".join(describe_fault(f) for f in s.faults) or "none"


def campaign_view(console: Console, d: Description) -> None:
    info = d.campaign
    assert info is not None
    date = f", {info.date.isoformat()}" if info.date else ""
    console.print(f"campaign {info.name} ({info.bench}{date}): {len(d.tests)} tests at {d.path}")
    if info.description:
        console.print(info.description)
    tests = Table(title="tests", title_justify="left")
    for name in (
        "test",
        "file",
        "duration s",
        "rate Hz",
        "channels",
        "nominal",
        "operating point",
        "ground truth (test time)",
    ):
        tests.add_column(name, no_wrap=name not in ("ground truth (test time)",))
    for file, s in zip(d.files, d.tests, strict=True):
        tests.add_row(
            s.test_id,
            file,
            f"{s.duration_s:.3f}",
            f"{s.rate_hz:.6g}",
            str(len(s.channels)),
            _nominal(s.nominal),
            s.operating_point or "-",
            _truth(s),
        )
    console.print(tests)
    console.print(
        _channels_table(
            "channels (over all tests, display units)", merge_channels(list(d.tests)), d.rates_hz
        )
    )


def test_view(console: Console, d: Description) -> None:
    s = d.tests[0]
    console.print(f"test {s.test_id} in {d.path}")
    if d.in_campaign:
        console.print(f"campaign: {d.in_campaign}")
    console.print(
        f"time: {s.t_start_s:.3f} s to {s.t_stop_s:.3f} s after ignition "
        f"(duration {s.duration_s:.3f} s, {s.n_samples} samples, {s.rate_hz:.6g} Hz)"
    )
    console.print(
        f"nominal: {_nominal(s.nominal)}"
        + (f"; operating point: {s.operating_point}" if s.operating_point else "")
    )
    console.print(f"ground truth: {_truth(s)}")
    for name, values in d.states:
        console.print(f"state {name}: {', '.join(values[:12]) or '-'}")
    console.print(
        _channels_table(f"channels ({len(s.channels)}, display units)", s.channels, d.rates_hz)
    )


def rrd_view(console: Console, d: RrdDescription) -> None:
    ids = ", ".join(f"{rec} ({app})" for app, rec in d.recordings)
    blueprint = "with a blueprint" if d.has_blueprint else "no blueprint"
    console.print(f"recording {d.path} ({d.size_bytes / 1e6:.1f} MB, {blueprint}): {ids}")
    campaign = d.properties.get("campaign", {})
    if campaign:
        console.print("campaign: " + ", ".join(f"{k} {v}" for k, v in sorted(campaign.items())))
    tests = Table(title="tests", title_justify="left")
    keys = sorted({k for v in d.tests.values() for k in v} - {"test_id"})
    tests.add_column("test", no_wrap=True)
    for key in keys:
        tests.add_column(key)
    for test_id, values in sorted(d.tests.items()):
        tests.add_row(test_id, *(_cell(values.get(k)) for k in keys))
    if d.tests:
        console.print(tests)
    for label, values in sorted(d.settings.items()):
        console.print(
            f"settings {label}: {values.get('source', '-')} (hash {values.get('hash', '-')})"
        )
    provenance = d.properties.get("provenance", {})
    if provenance:
        console.print("provenance: " + ", ".join(f"{k} {v}" for k, v in sorted(provenance.items())))


def _cell(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return "-" if value is None else str(value)
