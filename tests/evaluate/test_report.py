"""The report writer on hand-built result rows: files, columns, tables, plots."""

from __future__ import annotations

import itertools
import math

import pandas as pd

from workbench.evaluate.report import (
    RESULT_COLUMNS,
    TRADEOFF_COLUMNS,
    results_frame,
    scored_section,
    summary_markdown,
    write_report,
)

SECTIONS = ("M", "V1", "V2", "V3", "T", "any")


def fake_rows() -> list[dict]:
    rows = []
    cells = [("L3", "quick", "max"), ("L3", "slow", "low"), ("L1", "quick", "max"),
             ("nominal", "", "")]  # fmt: skip
    for (failure, tr, inten), seed, setting, diag, sec in itertools.product(
        cells, range(2), ("paper", "calibrated"), ("PI", "KF-P", "KF-T", "redline"), SECTIONS
    ):
        hit = failure == "L3" and sec in ("V2", "any") and diag != "KF-T"
        rows.append({
            "failure": failure, "transient": tr, "intensity": inten, "seed": seed,
            "diagnoser": diag, "section": sec, "gd": (90.0 + seed) if hit else 0.0,
            "fd": 1.0 if setting == "paper" else 0.0, "delay_s": 0.5 if hit else math.nan,
            "lead_s": 1.0 if hit and diag != "redline" else math.nan, "setting": setting,
            "redline_delay_s": 1.5 if failure == "L3" else math.nan, "fa_events": 0,
            "fa_firing": 2 if setting == "paper" else 0, "flagged": hit,
            "first_alarm_s": 14.5 if hit else math.nan,
        })  # fmt: skip
    return rows


def fake_tradeoff() -> pd.DataFrame:
    rows = []
    for scale, seed, diag in itertools.product((1.0, 2.0), range(2), ("PI", "KF-P")):
        for failure, sec in (("L3", "V2"), ("nominal", "any")):
            rows.append({
                "failure": failure, "transient": "quick" if failure == "L3" else "",
                "intensity": "max" if failure == "L3" else "", "seed": seed, "diagnoser": diag,
                "section": sec, "scale": scale, "gd": 100.0 / scale, "fd": 2.0 / scale,
                "fa_events": 1, "fa_firing": 10.0 / scale**2, "delay_s": 0.1 * scale,
            })  # fmt: skip
    return results_frame(rows, TRADEOFF_COLUMNS)


def test_scored_section() -> None:
    assert scored_section("L3") == "V2"
    assert scored_section("L2") == "V2"
    assert scored_section("L1") == "any"
    assert scored_section("nominal") == "any"


def test_results_frame_has_exact_columns_in_order() -> None:
    df = results_frame(fake_rows(), RESULT_COLUMNS)
    assert tuple(df.columns) == RESULT_COLUMNS
    assert list(df.columns[:10]) == ["failure", "transient", "intensity", "seed", "diagnoser",
                                     "section", "gd", "fd", "delay_s", "lead_s"]  # fmt: skip


def test_summary_has_paper_table_beside_ours() -> None:
    df = results_frame(fake_rows(), RESULT_COLUMNS)
    text = summary_markdown(df, fake_tradeoff(), {"seeds": 2})
    assert "## Setting: paper" in text and "## Setting: calibrated" in text
    assert "### L3: gd and fd [%]" in text
    # ours: mean of 90 and 91 on max quick; the paper's published 99.2 beside it
    l3 = text.split("### L3: gd and fd [%]")[1]
    pi_line = next(line for line in l3.splitlines() if line.startswith("| PI gd % |"))
    assert pi_line.split("|")[2].strip() == "90.5"
    assert "| *paper PI gd %* | *99.2* | *91.3* |" in text
    assert "*paper KF-T fd %*" in text
    assert "### Isolation" in text and "KF-P/V2" in text
    assert "### False alarms on nominal runs" in text
    assert "## Trade-off when the threshold varies" in text
    trade = text.split("## Trade-off when the threshold varies")[1]
    assert "| PI | 2 | 50.0 | 1.00 | 2.50 |" in trade  # gd 100/2, fd 2/2, alarms 10/2^2


def test_write_report_files(tmp_path) -> None:
    df = results_frame(fake_rows(), RESULT_COLUMNS)
    paths = write_report(tmp_path / "out", df, fake_tradeoff(), {"seeds": 2})
    names = sorted(p.name for p in paths)
    assert names == ["heatmap_calibrated.png", "heatmap_paper.png", "results.csv",
                     "summary.md", "tradeoff.csv", "tradeoff.png"]  # fmt: skip
    back = pd.read_csv(tmp_path / "out" / "results.csv", keep_default_na=False,
                       na_values=[""])  # fmt: skip
    assert tuple(back.columns) == RESULT_COLUMNS
    assert len(back) == len(df)
    for png in ("heatmap_paper.png", "tradeoff.png"):
        assert (tmp_path / "out" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    leftovers = [p.name for p in (tmp_path / "out").iterdir() if p.name.endswith(".tmp")]
    assert leftovers == []


def test_caveat_only_for_settings_with_repeated_false_alarms() -> None:
    df = results_frame(fake_rows(), RESULT_COLUMNS)
    text = summary_markdown(df, None, {})
    paper = text.split("## Setting: paper")[1]
    calibrated = text.split("## Setting: calibrated")[1].split("## Setting: paper")[0]
    assert "**Caution:** alarm events per nominal firing: PI (2), KF-P (2)" in paper
    assert "Caution" not in calibrated
