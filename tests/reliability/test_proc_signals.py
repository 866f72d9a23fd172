"""SIGINT and SIGTERM on real ``workbench`` processes: one line, exit 130 / 143, nothing left.

Each test starts the command in its own session (so that a signal to its process group, as a
terminal's Ctrl-C sends, does not reach pytest), waits until the command is at the interesting
point (a temporary output exists, Dask workers run, the ``rerun`` server runs, the CSV file is
open), sends the signal, and checks the exit code, standard error, temporaries and processes.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from workbench.io.atomic import TMP_SUFFIX

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "campaigns" / "campaign_2014"
TEST_FILE = CAMPAIGN / "T08.mcap"


def start(*args: str | Path, cwd: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "workbench.cli.main", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=cwd,
        start_new_session=True,
    )


#: A cap on each wait for a process (each step takes at most a few seconds on an idle machine):
#: the waits end on the process's progress (a file, a child process, an exit), and the cap only
#: guards against a process that neither progresses nor exits.
CAP_S = 600


def wait_for(condition: Callable[[], bool], proc: subprocess.Popen[str], what: str) -> None:
    deadline = time.monotonic() + CAP_S
    while not condition():
        if proc.poll() is not None:
            pytest.fail(f"exited {proc.returncode} before {what}: {proc.stderr.read()}")  # type: ignore[union-attr]
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def descendants(pid: int) -> set[int]:
    """Every living process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    found: set[int] = set()
    todo = [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found


def alive(pids: set[int]) -> set[int]:
    out = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.add(p)
    return out


def ended(proc: subprocess.Popen[str], code: int) -> str:
    """Wait for ``proc``; check the exit code and that standard error is one line."""
    _, err = proc.communicate(timeout=CAP_S)
    lines = err.strip().splitlines()
    assert proc.returncode == code, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_while_writing_removes_the_temporary(
    tmp_path: Path, signum: signal.Signals, code: int
) -> None:
    proc = start("replay", TEST_FILE, "-o", "out.rrd", cwd=tmp_path)
    wait_for(lambda: any(tmp_path.glob(f"*{TMP_SUFFIX}")), proc, "the temporary output")
    os.killpg(proc.pid, signum)
    line = ended(proc, code)
    assert line == ("workbench: interrupted (SIGINT)" if code == 130 else
                    "workbench: terminated (SIGTERM)")  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_ctrl_c_during_a_dask_sweep_stops_the_cluster(tmp_path: Path) -> None:
    proc = start("sweep", CAMPAIGN, "--workers", "2", "--out", "sw", cwd=tmp_path)
    seen: set[int] = set()

    def ignores_sigint(pid: int) -> bool:
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            return False
        mask = int(next(x for x in status.splitlines() if x.startswith("SigIgn:")).split()[1], 16)
        return bool(mask & (1 << (signal.SIGINT - 1)))

    def workers_running() -> bool:
        # the workers started (with SIGINT ignored), and the command handles SIGINT again
        seen.update(alive(descendants(proc.pid)))
        workers = {p for p in alive(seen) if ignores_sigint(p)}
        return len(workers) >= 2 and not ignores_sigint(proc.pid)

    wait_for(workers_running, proc, "the Dask worker processes")
    time.sleep(0.5)  # jobs under way
    seen.update(alive(descendants(proc.pid)))
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    assert ended(proc, 130) == "workbench: interrupted (SIGINT)"
    deadline = time.monotonic() + CAP_S  # the command closed its cluster before exiting
    while alive(seen) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert alive(seen) == set()
    assert not (tmp_path / "sw").exists() or list((tmp_path / "sw").iterdir()) == []


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_sigterm_stops_the_rerun_server_of_serve(tmp_path: Path) -> None:
    args = ["--web-port", str(_free_port()), "--grpc-port", str(_free_port())]
    proc = start("replay", TEST_FILE, "-o", "t.rrd", "--serve", *args, cwd=tmp_path)
    server: set[int] = set()

    def serving() -> bool:
        for p in alive(descendants(proc.pid)):
            with_name = Path(f"/proc/{p}/cmdline").read_bytes().split(b"\0")[0]
            if with_name.endswith(b"rerun"):
                server.add(p)
        return bool(server)

    wait_for(serving, proc, "the rerun server")
    proc.send_signal(signal.SIGTERM)  # to the command only, as a service manager does
    _, err = proc.communicate(timeout=CAP_S)
    assert proc.returncode == 143, err
    assert err.strip().splitlines()[-1] == "workbench: terminated (SIGTERM)"
    assert "Traceback" not in err
    assert alive(server) == set()
    assert (tmp_path / "t.rrd").is_file()  # written before serving; kept


def test_sigint_is_not_lost_while_a_csv_file_is_parsed(tmp_path: Path) -> None:
    # a CSV big enough that parsing it takes a while (pyarrow, its threads)
    n = 2_000_000
    t = np.arange(n) / 1000.0
    big = tmp_path / "big.csv"
    with big.open("w") as f:
        f.write("t,V2.P1 [Pa]\n")
        np.savetxt(f, np.column_stack([t, 1e5 + np.sin(t)]), fmt=["%.3f", "%.1f"], delimiter=",")
    proc = start("convert", big, "out.mcap", cwd=tmp_path)

    def csv_open() -> bool:
        try:
            return any(os.readlink(f"/proc/{proc.pid}/fd/{fd}") == str(big)
                       for fd in os.listdir(f"/proc/{proc.pid}/fd"))  # fmt: skip
        except OSError:
            return False

    wait_for(csv_open, proc, "the CSV file to be opened")
    os.killpg(proc.pid, signal.SIGINT)
    assert ended(proc, 130) == "workbench: interrupted (SIGINT)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.csv"]
