"""Failures: component faults L1-L3 (``docs/model.md``) and sensor faults, and their text grammar.

* L1: the GH2 control valve section is reduced by ``intensity`` (share of the nominal section);
* L2: the V2 outlet orifice section is reduced by ``intensity``;
* L3: a leak out of cavity 1 of the section; the leak orifice is sized so that it diverts
  ``intensity * q_nom`` at the design cavity-1 pressure (it follows sqrt(P1 - P_drain)).

Each ramps linearly from its onset over ``transient_s`` (0.01 s quick/A, 2 s slow/B) and persists.
Command-line grammar: ``KIND:SECTION:INTENSITY:TRANSIENT@ONSET`` with INTENSITY ``low`` / ``mid``
/ ``max`` or a number, TRANSIENT ``quick`` / ``slow`` or seconds, ONSET in test time [s]; sensor
faults name a channel: ``bias:V2.P2:0.5e5:quick@20`` (the section is the channel's prefix).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from workbench.channels import ALL_CHANNELS, SECTIONS
from workbench.errors import WorkbenchError
from workbench.record import Fault
from workbench.vocabulary import COMPONENT_FAULTS, INTENSITIES, SENSOR_FAULTS, TRANSIENTS

__all__ = ["INTENSITIES", "TRANSIENTS", "parse_fault_spec", "check_faults", "fault_table"]

_CODES = {"L1": 1.0, "L2": 2.0, "L3": 3.0}


def _number(text: str, what: str, spec: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise WorkbenchError(None, f"fault {spec!r}: {what} {text!r} is not a number") from None


def parse_fault_spec(spec: str) -> Fault:
    """Parse ``KIND:SECTION:INTENSITY:TRANSIENT@ONSET`` (see the module docstring)."""
    head, sep, onset_text = spec.partition("@")
    if not sep:
        raise WorkbenchError(
            None,
            f"fault {spec!r}: expected KIND:SECTION:INTENSITY:TRANSIENT@ONSET (missing '@ONSET')",
        )
    parts = head.split(":")
    if len(parts) != 4:
        raise WorkbenchError(
            None,
            f"fault {spec!r}: expected 4 fields KIND:SECTION:INTENSITY:"
            f"TRANSIENT before '@', got {len(parts)}",
        )
    kind, where, inten, trans = (p.strip() for p in parts)
    intensity = INTENSITIES[inten] if inten in INTENSITIES else _number(inten, "intensity", spec)
    transient = TRANSIENTS[trans] if trans in TRANSIENTS else _number(trans, "transient", spec)
    onset = _number(onset_text.strip(), "onset", spec)
    if kind in SENSOR_FAULTS:
        fault = Fault(kind, where.split(".", 1)[0], onset, transient, intensity, channel=where)
    else:
        fault = Fault(kind, where, onset, transient, intensity)
    check_faults([fault], where=f"fault {spec!r}")
    return fault


def check_faults(
    faults: Iterable[Fault], *, where: str = "simulation", duration_s: float | None = None
) -> None:
    """Reject faults the simulator cannot inject, naming the problem."""
    for f in faults:
        if f.kind not in COMPONENT_FAULTS + SENSOR_FAULTS:
            known = ", ".join(COMPONENT_FAULTS + SENSOR_FAULTS)
            raise WorkbenchError(None, f"{where}: unknown fault kind {f.kind!r} (known: {known})")
        if f.kind in COMPONENT_FAULTS:
            if f.kind == "L1" and f.section != "GH2":
                raise WorkbenchError(
                    None,
                    f"{where}: L1 is the GH2 feed valve: its section is 'GH2', not {f.section!r}",
                )
            if f.kind in ("L2", "L3") and f.section not in SECTIONS:
                raise WorkbenchError(
                    None, f"{where}: unknown section {f.section!r} (known: {', '.join(SECTIONS)})"
                )
            if not 0.0 <= f.intensity < 1.0:
                raise WorkbenchError(None, f"{where}: intensity {f.intensity} must be in [0, 1)")
        else:
            if f.channel not in ALL_CHANNELS:
                raise WorkbenchError(None, f"{where}: unknown channel {f.channel!r}")
            if f.kind == "dropout" and not 0.0 <= f.intensity <= 1.0:
                raise WorkbenchError(
                    None,
                    f"{where}: dropout intensity (share of samples lost) "
                    f"{f.intensity} must be in [0, 1]",
                )
        if f.transient_s < 0.0:
            raise WorkbenchError(None, f"{where}: transient {f.transient_s} s is negative")
        if duration_s is not None and not f.onset_s < duration_s:
            raise WorkbenchError(
                None, f"{where}: onset {f.onset_s} s is not before the test's end ({duration_s} s)"
            )


def fault_table(faults: Iterable[Fault], ignition_s: float) -> np.ndarray:
    """The kernel's table of component faults: rows [code, branch, onset_file_s, transient_s,
    intensity] (L1 rows have branch 0, unused)."""
    rows = []
    for f in faults:
        if f.kind in _CODES:
            branch = SECTIONS.index(f.section) if f.section in SECTIONS else 0
            rows.append(
                [_CODES[f.kind], branch, f.onset_s + ignition_s, f.transient_s, f.intensity]
            )
    return np.array(rows, dtype=np.float64).reshape(-1, 5)
