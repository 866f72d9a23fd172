"""Functional simulator of the MASCOTTE water cooling circuit, feed lines and chamber.

``simulate(SimSpec(...))`` returns a :class:`SimResult` (sensor record, truth, internal
signals); ``simulate_campaign(out_dir, name, specs)`` writes a campaign folder. The model is
described in ``docs/model.md``.
"""

from workbench.sim.campaign import simulate_campaign
from workbench.sim.params import BenchParams, default_bench
from workbench.sim.simulator import SimResult, SimSpec, simulate

__all__ = ["SimSpec", "SimResult", "simulate", "simulate_campaign", "BenchParams", "default_bench"]
