"""Progress: jobs report as they finish; a display on a terminal's standard error only."""

from __future__ import annotations

import os
import pty
import sys
import threading
from pathlib import Path

import pytest
from typer.testing import CliRunner

from workbench.cli import progress
from workbench.cli.main import app
from workbench.evaluate.cluster import reporting, run_jobs


def _square(x: int) -> int:
    return x * x


def test_serial_jobs_report_each_finished_job() -> None:
    seen: list[tuple[int, int]] = []
    out = run_jobs(_square, [1, 2, 3], workers=0, progress=lambda d, n: seen.append((d, n)))
    assert out == [1, 4, 9]
    assert seen == [(0, 3), (1, 3), (2, 3), (3, 3)]


def test_an_enclosing_reporting_block_is_told_when_no_callback_is_given() -> None:
    seen: list[tuple[int, int]] = []
    with reporting(lambda d, n: seen.append((d, n))):
        run_jobs(_square, [5, 6], workers=0)
    run_jobs(_square, [7], workers=0)  # outside the block: nobody is told
    assert seen == [(0, 2), (1, 2), (2, 2)]


def test_dask_jobs_report_as_they_finish(dask_address: str) -> None:
    seen: list[tuple[int, int]] = []
    out = run_jobs(_square, [1, 2, 3], scheduler=dask_address,
                   progress=lambda d, n: seen.append((d, n)))  # fmt: skip
    assert out == [1, 4, 9]
    assert seen[0] == (0, 3) and seen[-1] == (3, 3)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_nothing_is_drawn_when_stderr_is_not_a_terminal(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["simulate", str(tmp_path / "c"), "--duration", "1"])
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    assert not progress.enabled()
    with progress.work("anything") as report:  # a silent reporter: every call is a no-op
        report.phase("next")
        report.jobs(1, 2)
        assert list(report.steps("tests")(iter([0, 1]), 2)) == [0, 1]


def _stderr_on_a_terminal(
    args: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> tuple[int, str, str]:
    """Run ``workbench ARGS`` in this process with standard error on a pseudo-terminal."""
    leader, follower = pty.openpty()
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(leader, 65536)
            except OSError:  # the terminal closed
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    terminal = os.fdopen(follower, "w", buffering=1, encoding="utf-8")
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setenv("COLUMNS", "100")
    try:
        app(args, prog_name="workbench", standalone_mode=False)
        code = 0
    except SystemExit as e:  # pragma: no cover - an error would end here
        code = int(e.code or 0)
    finally:
        monkeypatch.setattr(sys, "stderr", sys.__stderr__)
        terminal.close()
        reader.join(timeout=300)  # ends as soon as the terminal is closed (a cap, not a wait)
        assert not reader.is_alive()
        os.close(leader)
    return code, capsys.readouterr().out, b"".join(chunks).decode(errors="replace")


def test_a_terminal_gets_the_display_and_quiet_removes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    args = ["-n", "2", "--duration", "1", "--rate", "100"]
    code, out, err = _stderr_on_a_terminal(["simulate", "c", *args], monkeypatch, capsys)
    assert code == 0, err
    assert "simulating 2 test(s)" in err
    assert "wrote 2 tests" in out and "done in" in out and "simulating" not in out
    code, out, err = _stderr_on_a_terminal(["simulate", "q", *args, "-q"], monkeypatch, capsys)
    assert code == 0, err
    assert err == "" and "wrote 2 tests" in out


def test_quiet_is_accepted_before_or_after_the_command(tmp_path: Path) -> None:
    for k, args in enumerate((["--quiet", "info"], ["info", "--quiet"], ["-q", "info"])):
        result = CliRunner().invoke(app, [*args, str(tmp_path / f"none{k}")])
        assert result.exit_code == 2 and "no such" in result.stderr.lower(), result.output
        assert progress.quiet()
    CliRunner().invoke(app, ["info", str(tmp_path / "none")])
    assert not progress.quiet()  # one command's --quiet does not outlive it
