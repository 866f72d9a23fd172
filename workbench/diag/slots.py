"""Self-describing layouts of the kernels' flat float64 vectors (parameters, state, output row).

A compiled kernel reads its parameters and state by integer index. Instead of numbering the
slots by hand, a layout is built from named blocks and the index constants are read off it::

    CUSUM = Block("cusum", ("mu0", "delta", "lambda"))
    PI_PRM = Layout("PI parameters", CUSUM, Block("rls", ("c0", "v0")))
    P_C0 = PI_PRM["c0"]             # 3
    PI_PRM.offset("rls")            # 3
    prm = PI_PRM.empty()            # all NaN
    PI_PRM.fill(prm, c0=9.6e-4, ...)
    PI_PRM.check_filled(prm, "PI/V2")  # names every slot still NaN

A vector starts as NaN so that a slot nobody wrote is caught before a run rather than read as 0.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from workbench.errors import WorkbenchError

__all__ = ["Block", "Layout"]


@dataclass(frozen=True)
class Block:
    """A named run of consecutive slots."""

    name: str
    slots: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.slots)


class Layout:
    """Blocks laid end to end: slot name -> index, block name -> offset, and the size."""

    def __init__(self, title: str, *blocks: Block) -> None:
        self.title = title
        self.blocks = blocks
        self._index: dict[str, int] = {}
        self._offset: dict[str, int] = {}
        i = 0
        for block in blocks:
            if block.name in self._offset:
                raise ValueError(f"{title}: block {block.name!r} twice")
            self._offset[block.name] = i
            for slot in block.slots:
                if slot in self._index:
                    raise ValueError(f"{title}: slot {slot!r} twice")
                self._index[slot] = i
                i += 1
        self.size = i

    def __getitem__(self, slot: str) -> int:
        return self._index[slot]

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return self.size

    def indices(self, *slots: str) -> tuple[int, ...]:
        """Indices of several slots, in the order given."""
        return tuple(self._index[s] for s in slots)

    def offset(self, block: str) -> int:
        """Index of the first slot of ``block``."""
        return self._offset[block]

    def empty(self) -> np.ndarray:
        """A vector of the layout's size, every slot NaN (not yet written)."""
        return np.full(self.size, np.nan)

    def fill(self, vector: np.ndarray, **values: float) -> np.ndarray:
        """Write slots by name (an unknown name is a ``KeyError``); returns ``vector``."""
        for slot, v in values.items():
            vector[self._index[slot]] = v
        return vector

    def missing(self, vector: np.ndarray) -> list[str]:
        """Names of the slots of ``vector`` that are still NaN."""
        names = list(self._index)
        return [names[i] for i in np.flatnonzero(np.isnan(vector[: self.size]))]

    def check_filled(self, vector: np.ndarray, who: str) -> None:
        """A :class:`WorkbenchError` naming the slots of ``vector`` never written (NaN)."""
        if vector.shape != (self.size,):
            raise WorkbenchError(
                None, f"{who}: {self.title} has {vector.size} slots, expected {self.size}"
            )
        unset = self.missing(vector)
        if unset:
            raise WorkbenchError(None, f"{who}: {self.title} not set: {', '.join(unset)}")
