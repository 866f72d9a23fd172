"""``workbench diagnose PATH``: run every diagnoser on a test file or a campaign's tests."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def diagnose(
    path: Annotated[Path, typer.Argument(help="A test file or a campaign folder.")],
    settings_file: Annotated[
        Path | None,
        typer.Option(
            "--settings",
            "-s",
            help="Settings TOML (default: calibrated on the "
            "campaign's nominal tests, else defaults).",
        ),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Save the full outputs (Parquet).")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing --out.")] = False,
) -> None:
    """Print per test which diagnoser flagged which branch, first alarm, flagged share."""
    from workbench.diag.run import diagnose_path

    if out is not None:
        from workbench.io.atomic import refuse_overwrite

        refuse_overwrite(out, force)
    result = diagnose_path(path, settings_file)
    typer.echo(f"settings: {result.settings_source} ({result.settings_hash})")
    for test_id, rows in result.summaries:
        flagged = [r for r in rows if r["first_alarm_s"] is not None]
        if not flagged:
            typer.echo(f"{test_id}: no flag")
            continue
        typer.echo(f"{test_id}:")
        for r in flagged:
            typer.echo(
                f"  {r['key']:<12} first alarm {r['first_alarm_s']:8.3f} s   "
                f"flagged {100 * r['flagged_share']:6.2f} %   alarms {r['alarms']}"
            )
    if out is not None:
        from workbench.diag.output import write_traces_parquet

        write_traces_parquet(out, result.tables, result.settings)
        typer.echo(f"wrote {out}")
