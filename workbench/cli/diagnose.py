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
    skipped = dict(result.skipped)
    verdicts = dict(result.verdicts)
    for test_id, rows in result.summaries:
        flagged = [r for r in rows if r["first_alarm_s"] is not None]
        typer.echo(f"{test_id}: no flag" if not flagged else f"{test_id}:")
        if skipped.get(test_id):
            typer.echo(f"  not run, channels missing: {_skipped_text(skipped[test_id])}")
        for r in flagged:
            typer.echo(
                f"  {r['key']:<12} first alarm {r['first_alarm_s']:8.3f} s   "
                f"flagged {100 * r['flagged_share']:6.2f} %   alarms {r['alarms']}"
            )
        for line in verdicts[test_id].lines() if test_id in verdicts else ():
            typer.echo(f"  verdict {line}")
    if out is not None:
        from workbench.diag.output import write_traces_parquet

        write_traces_parquet(out, result.tables, result.settings)
        typer.echo(f"wrote {out}")


def _skipped_text(missing: dict[str, tuple[str, ...]], most: int = 6) -> str:
    """``PI/V2 (V2.P2, V2.Q), ...`` for the first ``most`` diagnosers, then a count."""
    items = [f"{key} ({', '.join(chs)})" for key, chs in missing.items()]
    more = f", and {len(items) - most} more" if len(items) > most else ""
    return ", ".join(items[:most]) + more
