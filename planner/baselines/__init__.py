"""Baseline planners, registered with the planner registry on import.

=============== ==========================================================================
``population``  random joint compass moves scored by distance to the frontier
                (Rooker and Birk; the paper's comparison method, refs [3], [13])
``frontier``    greedy utility - beta * distance frontier assignment, no radio constraint
                (Burgard et al., explore_lite)
``fixed-base``  the pack planner tied to a fixed base station at its start (refs [1], [2])
=============== ==========================================================================

``planner.interface`` cannot import this package (the baselines import it), so the
run loop imports ``planner.baselines`` once to make the names known.
"""

from __future__ import annotations

import numpy as np

from planner.baselines.fixed_base import FixedBasePlanner
from planner.baselines.frontier import FrontierPlanner
from planner.baselines.population import PopulationPlanner
from planner.config import PlannerConfig
from planner.interface import Planner, known_planners, register_planner
from planner.spec import PackSpec

__all__ = ["FixedBasePlanner", "FrontierPlanner", "PopulationPlanner"]


def _population(config: PlannerConfig, spec: PackSpec, rng: np.random.Generator) -> Planner:
    return PopulationPlanner(config, spec, rng)


def _frontier(config: PlannerConfig, spec: PackSpec, rng: np.random.Generator) -> Planner:
    return FrontierPlanner(config, spec)


def _fixed_base(config: PlannerConfig, spec: PackSpec, rng: np.random.Generator) -> Planner:
    return FixedBasePlanner(config, spec)


for _name, _factory in (("population", _population), ("frontier", _frontier), ("fixed-base", _fixed_base)):
    if _name not in known_planners():
        register_planner(_name, _factory)
