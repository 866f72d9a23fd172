"""The fault vocabulary shared by the simulator, the campaigns, the benchmark, the check and
the recordings: fault kinds, transient types, intensity levels, how a fault and a test's
nominal flag are written, and how alarms are counted.

* kinds: the paper's component failures ``L1`` (GH2 valve obstruction), ``L2`` (outlet
  orifice obstruction), ``L3`` (cavity leak), and sensor faults that name a channel;
* transients: ``quick`` (paper's type A, a 0.01 s ramp) and ``slow`` (type B, 2 s); a ramp of
  at most :data:`QUICK_MAX_S` is quick;
* intensities: ``low``, ``mid``, ``max``, a fraction of the nominal value (0.1, 0.3, 0.5);
* the nominal flag of a test (``True``, ``False`` or ``None``) reads :data:`NOMINAL_TEXT`;
* an alarm event is a rising edge of a flag (:func:`alarm_events`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from workbench.record import Fault

__all__ = [
    "COMPONENT_FAULTS",
    "SENSOR_FAULTS",
    "FAULT_KINDS",
    "TRANSIENTS",
    "QUICK_MAX_S",
    "INTENSITIES",
    "NOMINAL_TEXT",
    "transient_name",
    "nominal_text",
    "fault_where",
    "fault_text",
    "alarm_events",
]

#: Component failures of the paper (section VII.E).
COMPONENT_FAULTS: tuple[str, ...] = ("L1", "L2", "L3")
#: Sensor faults (beyond the paper); they name the affected channel.
SENSOR_FAULTS: tuple[str, ...] = ("bias", "drift", "stuck", "dropout")
FAULT_KINDS: tuple[str, ...] = COMPONENT_FAULTS + SENSOR_FAULTS

#: Transient type -> ramp duration [s] (paper's A quick, B slow).
TRANSIENTS: dict[str, float] = {"quick": 0.01, "slow": 2.0}
#: Longest ramp [s] still called quick (between the two types, an order of magnitude from each).
QUICK_MAX_S = 0.1
#: Intensity level -> fraction of the nominal value.
INTENSITIES: dict[str, float] = {"low": 0.1, "mid": 0.3, "max": 0.5}

#: A test's nominal flag as text: ran without anomaly, with one, or not annotated.
NOMINAL_TEXT: dict[bool | None, str] = {True: "nominal", False: "anomalous", None: "not annotated"}


def transient_name(transient_s: float) -> str:
    """``quick`` for a ramp of at most :data:`QUICK_MAX_S` seconds, else ``slow``."""
    return "quick" if transient_s <= QUICK_MAX_S else "slow"


def nominal_text(nominal: bool | None) -> str:
    """The nominal flag as text (:data:`NOMINAL_TEXT`)."""
    return NOMINAL_TEXT[nominal]


def fault_where(fault: Fault) -> str:
    """Where a fault acts: its channel for a sensor fault (``V3.T_out``), else its section."""
    return (fault.channel or fault.section) if fault.is_sensor_fault else fault.section


def fault_text(fault: Fault, *, sign: bool = False, details: bool = False) -> str:
    """``L3 V2 at 16.000 s`` (``+16.000 s`` with ``sign``); with ``details`` the transient
    and the intensity follow: ``L3 V2 at 16.000 s, quick (0.01 s), intensity 0.5``
    (a sensor fault has no transient type: ``drift V3.T_out at 30.000 s, intensity 0.05``)."""
    onset = f"{fault.onset_s:+.3f}" if sign else f"{fault.onset_s:.3f}"
    text = f"{fault.kind} {fault_where(fault)} at {onset} s"
    if not details:
        return text
    if fault.is_sensor_fault:
        return f"{text}, intensity {fault.intensity:g}"
    return (
        f"{text}, {transient_name(fault.transient_s)} ({fault.transient_s:g} s), "
        f"intensity {fault.intensity:g}"
    )


def alarm_events(flag: np.ndarray) -> int:
    """Number of alarm events of a boolean flag row: its rising edges, plus one if it is
    raised at the first sample."""
    f = np.asarray(flag, dtype=bool)
    if f.size == 0:
        return 0
    return int(f[0]) + int(np.count_nonzero(f[1:] & ~f[:-1]))
