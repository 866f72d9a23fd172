"""``workbench calibrate CAMPAIGN -o settings.toml``: diagnoser settings from nominal tests, and
what they can detect."""

from __future__ import annotations

import datetime as dt
from pathlib import Path
from typing import Annotated

import typer

from workbench.cli.options import Force, output_option


def calibrate(
    campaign: Annotated[Path, typer.Argument(help="A campaign folder with nominal tests.")],
    out: Annotated[Path, output_option("Settings TOML file to write.", "--out")],
    force: Force = False,
    target: Annotated[
        float | None,
        typer.Option(
            metavar="FLOAT",
            help="Expected false alarms per firing, all residuals together "
            "(default: target_false_alarms of the default settings, 0.05).",
        ),
    ] = None,
    in_sample_only: Annotated[
        bool,
        typer.Option(
            "--in-sample-only",
            help="Skip the leave-one-out false-alarm count over the nominal tests (one "
            "calibration per test; the in-sample count is still given).",
        ),
    ] = False,
) -> None:
    """Identify c0, noise sigmas, mu0, delta, lambda and the operating-point redlines on the
    nominal tests, and say what each diagnoser can detect (lambda, delta, false alarms per
    firing in sample and leave-one-out, smallest L3 leak and L2 obstruction detected within
    1 s and 10 s). Example: workbench calibrate campaign/ -o settings.toml"""
    import workbench
    from workbench.campaign import open_campaign
    from workbench.diag.calibrate import calibrate_guarded
    from workbench.diag.capability import capability, capability_lines, redline_notes
    from workbench.diag.settings import default_settings, save_settings, settings_hash
    from workbench.errors import WorkbenchError
    from workbench.io.atomic import refuse_overwrite
    from workbench.sources import calibrated_label

    if target is not None:
        from workbench.checks import in_range

        in_range(target, "--target", 1e-9, 1e6)
    refuse_overwrite(out, force)
    base = default_settings()
    if target is not None:
        base = base.with_general(target_false_alarms=target)
    from workbench.cli import progress

    c = open_campaign(campaign)
    ids = [e.id for e in c.entries if e.nominal is True]
    if not ids:
        raise WorkbenchError(campaign, "no test marked nominal = true to calibrate on")
    what = "in sample" if in_sample_only else "in sample and leave-one-out"
    with progress.work(f"calibrating on the nominal tests (false alarms {what})", kernels=True):
        records = [c.load(i) for i in ids]  # read once: calibration, sensors, capability
        guarded = calibrate_guarded(
            records, loo=not in_sample_only, base=base, reference=c.info.reference
        )
    settings = guarded.settings
    with progress.work("what each diagnoser can detect"):
        caps = capability(settings, records, false_alarms=guarded.false_alarms())
    warnings = [f"warning: {w}" for w in guarded.warnings]
    for w in warnings:  # said before the file is written
        typer.echo(w, err=True)
    g = settings.general
    design = (
        f"design: at most {g.target_false_alarms:g} expected false alarm(s) per "
        f"{g.firing_s:g} s firing over all residuals at {g.rate_hz:g} Hz"
    )
    notes = redline_notes(settings, len(ids))
    lines = capability_lines(caps)
    stamp = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    header = [
        f"Diagnoser settings written by workbench calibrate {workbench.__version__} on {stamp}",
        f"campaign: {c.info.name} ({campaign})",
        f"nominal tests used: {', '.join(ids)}",
        design,
        "what each diagnoser can detect (FA: alarm events per nominal firing, in sample and "
        "leave-one-out; smallest failure detected, from the bench model; docs/diagnosers.md):",
        *(f"capability: {line}" for line in lines if "warning: " not in line),
        *warnings,
        *(line for line in lines if line.startswith("warning: ")),
        *(f"note: {n}" for n in notes),
        "values in SI units, rounded to 7 significant digits",
    ]
    save_settings(settings, out, header=header)
    typer.echo(calibrated_label(ids))
    typer.echo(f"wrote {out} (settings {settings_hash(settings)})")
    typer.echo(design)
    typer.echo(
        "what each diagnoser can detect (FA: alarm events per nominal firing, LOO: left out)"
    )
    for line in lines:
        typer.echo(line)
    for n in notes:
        typer.echo(f"note: {n}")
    typer.echo(progress.done_line())
