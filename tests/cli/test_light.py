"""What a fresh ``workbench`` process imports: only what the command needs (no wall time is
asserted, only which modules are loaded)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DEMO_TEST = ROOT / "campaigns" / "campaign_2014" / "T01.mcap"
#: Modules that cost a large part of a second to import and that ``info`` on MCAP files and
#: ``--version`` do not need.
HEAVY = (
    "pint",
    "numba",
    "pandas",
    "rerun",
    "scipy",
    "dask",
    "distributed",
    "pyarrow",
    "matplotlib",
    "asammdf",
    "nptdms",
)

_RUN = """
import json, sys
from workbench.cli import signals
calls = []
signals.quiet_library_handlers = lambda: calls.append("pyarrow.lib" in sys.modules)
from workbench.cli.main import app
try:
    app({args!r}, prog_name="workbench")
except SystemExit as e:
    assert e.code == 0, e.code
print("@@" + json.dumps({{"loaded": [m for m in {heavy!r} if m in sys.modules], "calls": calls}}))
import pyarrow.csv
print("@@" + json.dumps({{"calls": calls}}))
"""


def _fresh(args: list[str]) -> tuple[str, list[dict[str, list[object]]]]:
    """``workbench ARGS`` in a fresh interpreter on this checkout, then ``import pyarrow``:
    (what it printed, the two reports of heavy modules and pyarrow handler calls)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    code = _RUN.format(args=args, heavy=HEAVY)
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    reports = [json.loads(line[2:]) for line in lines if line.startswith("@@")]
    return "\n".join(line for line in lines if not line.startswith("@@")), reports


def test_info_on_an_mcap_test_imports_no_heavy_module() -> None:
    out, (during, after) = _fresh(["info", str(DEMO_TEST)])
    assert "test T01" in out and "V2.P1" in out
    assert during == {"loaded": [], "calls": []}
    # pyarrow, imported later by anyone, still gets its signal handlers turned off, at once
    assert after == {"calls": [True]}


def test_info_on_a_csv_test_quiets_pyarrow_when_it_reads(tmp_path: Path) -> None:
    path = tmp_path / "T.csv"
    path.write_text("t,V2.P1 [bar]\n0,45\n0.001,46\n")
    out, (during, after) = _fresh(["info", str(path)])
    assert "V2.P1" in out
    assert "pyarrow" in during["loaded"] and during["calls"] == [True]
    assert after == {"calls": [True]}  # once


@pytest.mark.parametrize("args", [["--version"], ["--help"]])
def test_version_and_help_import_no_heavy_module(args: list[str]) -> None:
    from workbench import __version__

    out, (during, _) = _fresh(args)
    assert during["loaded"] == []
    if args == ["--version"]:
        assert out.strip() == f"workbench {__version__}"
