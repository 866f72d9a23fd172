"""``workbench simulate OUT_DIR``: simulate firing tests and write a campaign folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def simulate(
    out_dir: Annotated[Path, typer.Argument(help="Campaign folder to write (created).")],
    tests: Annotated[
        int | None, typer.Option("--tests", "-n", help="Number of tests [default: 1].", min=1)
    ] = None,
    duration: Annotated[
        float | None,
        typer.Option("--duration", help="Test time after ignition [s] [default: 30]."),
    ] = None,
    rate: Annotated[
        float | None,
        typer.Option("--rate", help="Sample rate [Hz] [default: 1000; preset: 100]."),
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Base random seed.")] = None,
    fault: Annotated[
        list[str] | None,
        typer.Option(
            "--fault",
            help="KIND:SECTION:INTENSITY:TRANSIENT@ONSET, e.g. L3:V2:max:quick@18 or "
            "bias:V2.P2:5000:quick@20 (repeatable; every test carries it).",
        ),
    ] = None,
    fmt: Annotated[str, typer.Option("--format", help="mcap, parquet, csv or tdms.")] = "mcap",
    preset: Annotated[
        str | None,
        typer.Option(
            "--preset", help="A ready-made campaign (campaign_2014, campaign_2015_realistic)."
        ),
    ] = None,
    profile: Annotated[
        str,
        typer.Option(
            "--profile",
            help="ideal, realistic (test-to-test variation) or realistic-held (slow channels "
            "held on the record's time base); see docs/model.md.",
        ),
    ] = "ideal",
    force: Annotated[bool, typer.Option("--force", help="Replace existing files.")] = False,
    layout: Annotated[
        str | None,
        typer.Option("--layout", help="MCAP layout: blocks (default) or samples (per sample)."),
    ] = None,
) -> None:
    """Simulate tests (water circuit, feed lines, chamber, failures, sensors) into OUT_DIR."""
    from workbench.checks import finite, integer
    from workbench.cli.options import check_timing
    from workbench.errors import WorkbenchError
    from workbench.io import write_layout
    from workbench.sim.campaign import simulate_campaign
    from workbench.sim.failures import parse_fault_spec
    from workbench.sim.presets import PRESET_INFO, default_specs, preset_specs
    from workbench.sim.profile import check_profile
    from workbench.vocabulary import fault_where

    check_profile(profile)
    if tests is not None:
        integer(tests, "--tests", 1, 999)
    if seed is not None:
        integer(seed, "--seed", 0, 2**32 - 1)
    check_timing(30.0 if duration is None else duration, 1000.0 if rate is None else rate)
    faults = tuple(parse_fault_spec(text) for text in fault or ())
    for text, f in zip(fault or (), faults, strict=True):
        for key, x in (
            ("onset", f.onset_s),
            ("transient", f.transient_s),
            ("intensity", f.intensity),
        ):
            finite(x, f"--fault {text!r}: {key}")
    if preset is not None:
        if faults or tests is not None or duration is not None or profile != "ideal":
            raise WorkbenchError(
                None,
                "--preset fixes its tests: --tests, --duration, --profile and "
                "--fault cannot be combined with it",
            )
        specs = preset_specs(preset, rate_hz=rate, seed=seed)
        description, date = PRESET_INFO[preset]
        name = preset
    else:
        name = out_dir.name
        specs = default_specs(
            1 if tests is None else tests,
            30.0 if duration is None else duration,
            1000.0 if rate is None else rate,
            0 if seed is None else seed,
            faults,
            name,
            profile,
        )
        description, date = "simulated tests (workbench simulate)", None
    if layout is not None and (fmt != "mcap" or layout not in ("blocks", "samples")):
        raise WorkbenchError(None, f"--layout {layout} needs --format mcap (blocks or samples)")
    with write_layout(layout):
        toml_path = simulate_campaign(
            out_dir, name, specs, fmt, force=force, description=description, date=date
        )
    for s in specs:
        kinds = ", ".join(f"{f.kind} {fault_where(f)}@{f.onset_s:g}s" for f in s.faults)
        typer.echo(
            f"{s.test_id}: {s.duration_s:g} s at {s.rate_hz:g} Hz, Pc "
            f"{s.operating_point.pc_bar:g} bar, MR {s.operating_point.mr:g}, "
            f"{kinds or 'nominal'}"
        )
    typer.echo(f"wrote {len(specs)} tests and {toml_path}")
