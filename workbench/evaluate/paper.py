"""The paper's published Table 1 (failure L3, CUSUM lambda = 2, delta = noise sigma).

Columns in the paper's order: (intensity, transient). Values in percent, as printed.
"""

from __future__ import annotations

__all__ = ["TABLE1_COLUMNS", "TABLE1_L3"]

#: (intensity, transient) in the paper's column order.
TABLE1_COLUMNS: tuple[tuple[str, str], ...] = (
    ("max", "quick"),
    ("max", "slow"),
    ("mid", "quick"),
    ("mid", "slow"),
    ("low", "quick"),
    ("low", "slow"),
)

#: (diagnoser, metric) -> values in :data:`TABLE1_COLUMNS` order [%].
TABLE1_L3: dict[tuple[str, str], tuple[float, ...]] = {
    ("PI", "gd"): (99.2, 91.3, 98.76, 88.6, 61.0, 45.9),
    ("PI", "fd"): (1.4, 1.4, 1.41, 0.96, 1.34, 1.2),
    ("KF-P", "gd"): (99.3, 97.6, 99.27, 85.54, 99.27, 0.95),
    ("KF-P", "fd"): (0.02, 0.06, 0.03, 0.02, 0.03, 0.0),
    ("KF-T", "gd"): (96.2, 0.03, 78.54, 0.0, 0.01, 0.0),
    ("KF-T", "fd"): (0.02, 0.0, 0.02, 0.02, 0.02, 0.01),
}
