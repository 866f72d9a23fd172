"""Channel names of the data contract (``docs/formats.md``) and their SI units.

Channels are named ``<section>.<signal>``. The five water branches share one set of signals;
the combustion side has its own.
"""

from __future__ import annotations

__all__ = [
    "SECTIONS",
    "BRANCH_SIGNALS",
    "COMBUSTION_CHANNELS",
    "ALL_CHANNELS",
    "branch_channel",
    "si_unit",
    "is_known_channel",
]

#: Water-cooling branches: inlet chamber section, three middle sections, 2-D nozzle.
SECTIONS: tuple[str, ...] = ("M", "V1", "V2", "V3", "T")

#: Signals measured on every branch, with their SI unit.
BRANCH_SIGNALS: dict[str, str] = {
    "P1": "Pa",  # cavity 1 (inlet volume) pressure
    "P2": "Pa",  # cavity 2 (heated wall volume) pressure
    "Q": "kg/s",  # branch mass flow, flowmeter on the inlet line
    "T_in": "K",  # water temperature entering cavity 2
    "T_out": "K",  # water temperature leaving cavity 2
    "T_wall": "K",  # wall thermocouple
}

#: Combustion-side channels with their SI unit.
COMBUSTION_CHANNELS: dict[str, str] = {
    "chamber.Pc": "Pa",
    "chamber.MR": "1",  # mixture ratio O/F, dimensionless
    "GH2.Q": "kg/s",
    "GOX.Q": "kg/s",
    "GH2.P": "Pa",
    "GOX.P": "Pa",
}


def branch_channel(section: str, signal: str) -> str:
    """Channel name of ``signal`` on ``section``: ``branch_channel("V2", "P1") == "V2.P1"``."""
    return f"{section}.{signal}"


#: Every channel of the contract, branches first, in a stable order.
ALL_CHANNELS: tuple[str, ...] = tuple(
    branch_channel(s, sig) for s in SECTIONS for sig in BRANCH_SIGNALS
) + tuple(COMBUSTION_CHANNELS)

_UNITS: dict[str, str] = {
    **{branch_channel(s, sig): u for s in SECTIONS for sig, u in BRANCH_SIGNALS.items()},
    **COMBUSTION_CHANNELS,
}


def is_known_channel(name: str) -> bool:
    """True for a channel of the data contract."""
    return name in _UNITS


def si_unit(name: str) -> str | None:
    """SI unit of a contract channel, or ``None`` for a channel outside the contract."""
    return _UNITS.get(name)
