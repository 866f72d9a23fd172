"""Fault isolation: from the flags of the diagnosers and sensor checks to a verdict per test
and time that names the fault class and the branch or channel, once its evidence has
settled.

- :mod:`~workbench.diag.isolation.signatures`: the signature table (how each fault class
  moves each residual of its branch) and its scoring;
- :mod:`~workbench.diag.isolation.rules`: the raw verdicts of one column of flags (stuck
  channels, a change common to every branch, L1 with its physical cause, the signature of
  each branch, echoes);
- :mod:`~workbench.diag.isolation.settle`: a raw verdict is named once it has held, without
  a rival class fitting the evidence as well, for ``SETTLE_S``; until then it is "pending";
- :mod:`~workbench.diag.isolation.stream`: :class:`Isolator` (block by block, causal) and
  :func:`isolate` (a whole test);
- :mod:`~workbench.diag.isolation.verdicts`: :class:`Verdict`, :class:`VerdictSpan`,
  :class:`TestVerdict` and how the benchmark reads them.

Dropouts are not flags: they are reported as gaps with their length.
"""

from __future__ import annotations

from workbench.diag.isolation.rules import COMMON_BRANCHES
from workbench.diag.isolation.rules import evaluate as _evaluate
from workbench.diag.isolation.settle import SETTLE_S
from workbench.diag.isolation.signatures import (
    ANY,
    COMPONENT_DIAGNOSERS,
    CROSS_BRANCH,
    LATE_DOWN,
    LATE_UP,
    MARGIN,
    MAYBE_DOWN,
    MAYBE_UP,
    OVERDUE_S,
    PROMPT_DOWN,
    PROMPT_UP,
    RELATIONS,
    SIGNATURES,
    SIGNED,
    THERMAL_DIAGNOSERS,
    flag_signs,
)
from workbench.diag.isolation.stream import Isolator, isolate
from workbench.diag.isolation.verdicts import (
    TestVerdict,
    Verdict,
    VerdictSpan,
    median_step,
    true_class,
    verdict_class,
)

__all__ = [
    "ANY",
    "COMMON_BRANCHES",
    "COMPONENT_DIAGNOSERS",
    "CROSS_BRANCH",
    "LATE_DOWN",
    "LATE_UP",
    "MARGIN",
    "MAYBE_DOWN",
    "MAYBE_UP",
    "OVERDUE_S",
    "PROMPT_DOWN",
    "PROMPT_UP",
    "RELATIONS",
    "SETTLE_S",
    "SIGNATURES",
    "SIGNED",
    "THERMAL_DIAGNOSERS",
    "Isolator",
    "TestVerdict",
    "Verdict",
    "VerdictSpan",
    "flag_signs",
    "isolate",
    "median_step",
    "true_class",
    "verdict_class",
    "_evaluate",
]
