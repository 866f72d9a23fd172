"""``workbench calibrate CAMPAIGN -o settings.toml``: diagnoser settings from nominal tests."""

from __future__ import annotations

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
) -> None:
    """Identify c0, noise sigmas, mu0, delta, lambda and redline bands on the nominal tests."""
    from workbench.diag.calibrate import calibrate_campaign, calibration_report
    from workbench.diag.registry import REGISTRY
    from workbench.diag.settings import default_settings, save_settings, settings_hash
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

    with progress.work("calibrating on the nominal tests"):
        settings, ids = calibrate_campaign(campaign, base=base)
    save_settings(settings, out)
    typer.echo(calibrated_label(ids))
    typer.echo(f"wrote {out} (settings {settings_hash(settings)})")
    from workbench.campaign import open_campaign

    c = open_campaign(campaign)
    report = calibration_report([c.load(i) for i in ids], settings)
    g = settings.general
    typer.echo(
        f"design: at most {g.target_false_alarms:g} expected false alarm(s) per "
        f"{g.firing_s:g} s firing over all residuals at {g.rate_hz:g} Hz"
    )
    typer.echo(f"{'residual':<12} {'lambda':>9} {'expected/test':>14} {'observed/test':>14}")
    for row in report:
        name, sec = row["key"].split("/")
        if not REGISTRY[name].has_cusum:
            continue
        lam = settings.get(name, sec).lambda_
        typer.echo(
            f"{row['key']:<12} {lam:>9.3g} {row['expected']:>14.3g} {row['observed']:>14.3g}"
        )
