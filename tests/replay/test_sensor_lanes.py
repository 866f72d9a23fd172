"""Sensor lanes of the replay: verdict lanes per test and branch, sensor-check and gaps lanes,
and the verdict lines ``replay`` prints; on the shipped archive's T11 (V1.P2 stuck, M.Q
dropout) end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.diag.isolation import TestVerdict, Verdict, VerdictSpan
from workbench.replay import readback, sensor_lanes
from workbench.replay.run import replay
from workbench.replay.summary import verdict_lines

ROOT = Path(__file__).resolve().parents[2]
T11 = ROOT / "campaigns" / "campaign_2014" / "T11.mcap"


def _verdict() -> TestVerdict:
    stuck = Verdict("stuck", "V1.P2")
    leak = Verdict("L3", "V2", support=("PI", "KF-P"))
    l1 = Verdict("L1", "GH2", support=("KF-T/V1",))
    return TestVerdict(
        spans=[
            VerdictSpan(5.0, 8.0, (stuck,)),
            VerdictSpan(8.0, 9.0, (stuck, leak)),
            VerdictSpan(12.0, 14.0, (l1,)),
        ],
        gaps={"M.Q": [(3.0, 0.02), (3.5, 0.01), (9.0, 0.05)], "V1.Q": [(1.0, 0.1)]},
    )


def test_verdict_lanes_per_test_and_per_branch() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    v = _verdict()
    times, labels = sensor_lanes.verdict_lane(v, t)
    assert times == [0.0, 5.0, 8.0, 9.0, 12.0, 14.0]
    assert labels[0] == "none" and labels[1] == "V1.P2 stuck"
    assert labels[2].startswith("V1.P2 stuck; L3 leak") and labels[3] == "none"
    assert labels[4].startswith("L1 GH2") and labels[5] == "none"
    times, labels = sensor_lanes.verdict_lane(v, t, "V1")
    assert (times, labels) == ([0.0, 5.0, 9.0], ["none", "V1.P2 stuck", "none"])
    times, labels = sensor_lanes.verdict_lane(v, t, "V2")
    assert times == [0.0, 8.0, 9.0] and labels[1].startswith("L3 leak, V2")
    # L1 is a feed-line fault: on no water branch; a branch without a verdict gets no lane
    assert sensor_lanes.verdict_lane(v, t, "V3") == ([], [])


def test_gaps_lane_merges_close_gaps_and_gives_their_length() -> None:
    times, labels = sensor_lanes.gaps_lane(_verdict(), "M")
    assert times == [3.0, 3.51, 9.0, 9.05]
    assert labels == [
        "Q: 2 gaps, longest 0.020 s, 0.030 s lost",
        "ok",
        "Q: 1 gap, longest 0.050 s, 0.050 s lost",
        "ok",
    ]
    assert sensor_lanes.gaps_lane(_verdict(), "V3") == ([], [])


def test_t11_replay_shows_the_stuck_sensor_and_the_dropout(tmp_path: Path) -> None:
    rrd = tmp_path / "t11.rrd"
    result = replay(T11, output=rrd, active="T11/M")
    lines = verdict_lines(result)
    assert lines[0] == "T11:"
    assert any("V1.P2 stuck" in line for line in lines)
    assert any("M.Q dropout:" in line for line in lines)
    data = readback.read_rrd(rrd, content="/T11/A/**")

    def states(path: str) -> list[str]:
        return data[path].strings("StateChange:state")

    test_lane = states(sensor_lanes.verdict_path("T11", "A"))
    assert test_lane[0] == "none" and "V1.P2 stuck" in test_lane
    at = data[sensor_lanes.verdict_path("T11", "A")].timelines["test_time"] / 1e9
    assert 25.0 < at[test_lane.index("V1.P2 stuck")] < 26.0  # stuck from 25 s, hold 0.25 s
    assert "V1.P2 stuck" in states(sensor_lanes.branch_verdict_path("T11", "A", "V1"))
    assert "stuck P2" in states(sensor_lanes.sensor_path("T11", "A", "V1"))
    gaps = states(sensor_lanes.gaps_path("T11", "A", "M"))
    assert gaps[0] == "ok" and gaps[1].startswith("Q: ") and "gaps, longest" in gaps[1]
    gap_at = data[sensor_lanes.gaps_path("T11", "A", "M")].timelines["test_time"][1] / 1e9
    assert 40.0 <= gap_at < 41.0
    # nothing on the branches without a fault
    assert sensor_lanes.sensor_path("T11", "A", "V3") not in data
    assert sensor_lanes.branch_verdict_path("T11", "A", "M") not in data


def test_the_sensor_lanes_of_docs_replay_md_are_the_paths_written() -> None:
    import re

    text = (ROOT / "docs" / "replay.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```text\n(.*?)```", text, flags=re.S)
                if b.startswith("/<test>/<label>/verdict")]  # fmt: skip
    documented = {line.split()[0] for line in block.splitlines() if line.startswith("/")}
    produced = {
        sensor_lanes.verdict_path("TESTID", "LABEL"),
        sensor_lanes.branch_verdict_path("TESTID", "LABEL", "SECTION"),
        sensor_lanes.sensor_path("TESTID", "LABEL", "SECTION"),
        sensor_lanes.gaps_path("TESTID", "LABEL", "SECTION"),
    }
    shown = {"TESTID": "<test>", "LABEL": "<label>", "SECTION": "<section>"}
    for token, name in shown.items():
        produced = {p.replace(token, name) for p in produced}
    assert documented == produced
