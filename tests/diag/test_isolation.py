"""Isolation: flags (with their signs) to verdicts, on hand-built columns and traces."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.diag.base import Trace
from workbench.diag.isolation import (
    OVERDUE_S,
    PROMPT_UP,
    RELATIONS,
    SIGNATURES,
    _evaluate,
    isolate,
)

AVAILABLE = [f"{r}/{s}" for r in (*RELATIONS, "PI", "KF-P", "KF-T", "redline")
             for s in ("M", "V1", "V2", "V3", "T")]  # fmt: skip


def texts(column: dict[str, int]) -> list[str]:
    return [v.text for v in _evaluate(column, AVAILABLE)]


def test_leak_and_obstruction_are_named_with_their_branch_and_support() -> None:
    leak = {"orifice/V2": 1, "outlet/V2": 1, "energy/V2": 1, "wall/V2": 1, "heating/V2": 1,
            "PI/V2": 1, "KF-P/V2": 1}  # fmt: skip
    assert texts(leak) == [
        "L3 leak, V2 (orifice+, outlet+, energy+, wall+, heating+, PI, KF-P agree)"
    ]
    assert texts({"outlet/V3": -1, "energy/V3": -1, "redline/V3": 1}) == [
        "L2 outlet obstruction, V3 (outlet-, energy-, redline agree)"
    ]


@pytest.mark.parametrize("signal", ["Q", "P1", "P2", "T_in", "T_out", "T_wall"])
@pytest.mark.parametrize("sign", [+1, -1])
def test_each_sensor_signature_names_its_channel_and_sign(signal: str, sign: int) -> None:
    # the residuals it moves at once (not the late or adaptive ones)
    column = {f"{r}/V1": sign * (1 if s > 0 else -1) for r, s in SIGNATURES[signal].items()
              if abs(s) in (1, PROMPT_UP)}  # fmt: skip
    (v,) = _evaluate(column, AVAILABLE)
    assert (v.kind, v.where, v.sign) == ("bias/drift", f"V1.{signal}", sign)


def test_energy_alone_names_the_more_visible_t_out() -> None:
    # the energy balance alone reads a wall-probe bias as a T_out bias of the other sign
    (v,) = _evaluate({"energy/V1": -1}, AVAILABLE)
    assert (v.kind, v.where, v.sign) == ("bias/drift", "V1.T_out", -1)


def test_the_wall_relation_tells_the_wall_probe_from_t_out_and_a_leak_from_the_flowmeter() -> None:
    (v,) = _evaluate({"wall/V1": 1}, AVAILABLE)
    assert (v.kind, v.where, v.sign) == ("bias/drift", "V1.T_wall", 1)
    (v,) = _evaluate({"energy/V1": -1, "wall/V1": 1}, AVAILABLE)
    assert (v.kind, v.where, v.sign) == ("bias/drift", "V1.T_wall", 1)
    leak = {"orifice/V2": 1, "outlet/V2": 1, "energy/V2": 1, "wall/V2": 1}
    assert _evaluate(leak, AVAILABLE)[0].kind == "L3"


def test_l1_is_never_put_on_a_water_branch_by_a_wall_flag() -> None:
    # KF-T on two branches is L1; a wall residual moving beside it on a third is L1's echo
    column = {"KF-T/M": 1, "KF-T/V1": 1, "wall/V3": 1, "energy/V3": -1}
    (v,) = _evaluate(column, AVAILABLE)
    assert v.kind == "L1"


def test_supply_residual_tells_a_flowmeter_bias_from_a_leak() -> None:
    # the leak's water no longer cools cavity 2 (wall, heating); a flowmeter bias does not
    partial = {"orifice/V2": 1, "outlet/V2": 1, "energy/V2": 1}
    assert _evaluate({**partial, "wall/V2": 1, "heating/V2": 1}, AVAILABLE)[0].kind == "L3"
    (v,) = _evaluate({**partial, "supply/V2": 1}, AVAILABLE)
    assert (v.kind, v.where) == ("bias/drift", "V2.Q")
    (v,) = _evaluate(partial, AVAILABLE)
    assert (v.kind, v.where) == ("bias/drift", "V2.Q")


def test_stuck_explains_its_branch_and_cross_branch_echoes_are_dropped() -> None:
    column = {"stuck/V1.P2": 1, "KF-P/V1": 1, "PI/V1": 1, "orifice/V1": -1, "outlet/V1": 1}
    assert texts(column) == ["V1.P2 stuck"]
    # a T_in bias on V2 also pulls the other branches' inlet residuals the other way
    echo = {"energy/V2": -1, "inlet/V2": 1, "inlet/M": -1, "inlet/T": -1}
    assert texts(echo) == ["V2.T_in bias/drift + (energy-, inlet+)"]


def test_thermal_flags_on_several_branches_are_l1_and_a_lone_flag_is_unexplained() -> None:
    assert texts({"KF-T/M": 1, "KF-T/V2": 1, "redline/T": 1}) == [
        "L1 GH2 valve obstruction (KF-T/M, KF-T/V2, redline/T)"
    ]
    assert texts({"KF-P/M": 1}) == ["unexplained: KF-P/M only"]


def _trace(key: str, t: np.ndarray, flag: np.ndarray, s1: np.ndarray | None = None) -> Trace:
    diagnoser, section = key.split("/")
    z = np.zeros(t.size)
    s1 = z if s1 is None else s1
    return Trace(diagnoser, section, t, z, z, z, z, s1, z, 1.0, flag, z.astype(np.int8))


def test_isolate_keeps_a_verdict_pending_until_its_evidence_settles() -> None:
    t = np.arange(0.0, 30.0, 0.01)
    up = (t >= 10.0).astype(float) * 5.0
    traces = [
        _trace("KF-P/V2", t, t >= 9.9),
        _trace("orifice/V2", t, t >= 10.0, up),
        _trace("outlet/V2", t, t >= 10.2, up),
        _trace("energy/V2", t, t >= 10.5, up),
        _trace("supply/V2", t, np.zeros(t.size, bool)),  # silent: no flowmeter or P1 fault
    ]
    tv = isolate(traces)
    # the orifice residual alone fits a P1 and a P2 fault, then orifice, outlet and energy
    # fit a leak and a flowmeter bias (no wall or heating relation here): pending, with the
    # evidence and the candidates; the supply residual still silent OVERDUE_S after the
    # first flag rules the flowmeter out, and the leak is named from then on
    assert [(s.start_s, s.text) for s in tv.spans] == [
        (pytest.approx(9.9), "pending: V2 (KF-P/V2)"),
        (pytest.approx(10.0), "pending: V2 (orifice+; V2.P2 + or V2.P1 - or L3)"),
        (pytest.approx(10.2), "pending: V2 (orifice+, outlet+, KF-P; L3 or V2.Q +)"),
        (pytest.approx(10.5), "pending: V2 (orifice+, outlet+, energy+, KF-P; L3 or V2.Q +)"),
        (pytest.approx(9.9 + OVERDUE_S), "L3 leak, V2 (orifice+, outlet+, energy+, KF-P agree)"),
    ]
    main = tv.main(10.0, 30.0)
    assert main is not None and main.names("L3", "V2") and not main.names("L3", "V1")
    # a pending state is no verdict: nothing is named before the leak
    assert tv.main(0.0, 9.9 + OVERDUE_S) is None
    assert tv.lines()[-1].endswith("L3 leak, V2 (orifice+, outlet+, energy+, KF-P agree)")
    assert isolate([_trace("KF-P/V2", t, np.zeros(t.size, bool))]).spans == []


def test_a_leak_s_echo_in_another_branch_s_cross_branch_residual_is_dropped() -> None:
    # a large V2 leak raises its flow, and the supply residual of branch T moves the other way
    leak = {"orifice/V2": 1, "outlet/V2": 1, "energy/V2": 1, "wall/V2": 1, "heating/V2": 1}
    (v,) = _evaluate({**leak, "supply/T": -1}, AVAILABLE)
    assert (v.kind, v.where) == ("L3", "V2")
