"""The DFS tether guard (``[planner] tether_guard``, ``planner/placement.py``): a robot with no
admissible candidate does not stay put linked to its parent through a known wall."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.belief import FREE, OCCUPIED, UNKNOWN, BeliefMap
from planner.config import PlannerConfig
from planner.pack import PackPlanner
from planner.spec import PackSpec, Ranges
from planner.tether import TETHER
from tests.planner.test_pack import check_plan

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
PAPER_HOP = replace(PlannerConfig(), union_gain=False, travel_price="path", hop_gain="robot", keep_formation=False,
                    hop_scale=1.0)  # fmt: skip
"""The world below is built for the paper's hop of R_c and its scoring (the default before the tenth session)."""


def _wall_world() -> tuple[BeliefMap, np.ndarray]:
    """Two robots 22 apart on either side of a long known wall (a path of about 250 between
    them), unknown space beyond the left one: its DFS hop leaves the right one no candidate."""
    belief = BeliefMap.empty(200, 200)
    belief.cells[:] = FREE
    belief.cells[:, :60] = UNKNOWN
    belief.cells[0:170, 100:103] = OCCUPIED
    return belief, np.array([[90.0, 50.0], [112.0, 50.0]])


@pytest.mark.parametrize("guard", [False, True])
def test_no_stay_linked_through_a_known_wall(guard: bool) -> None:
    belief, positions = _wall_world()
    planner = PackPlanner(replace(PAPER_HOP, tether_guard=guard), SPEC)
    plan = planner.plan(belief, positions)
    check_plan(plan, positions, belief)
    transit = Ranges.of(PlannerConfig(), SPEC).transit_range
    distances = planner.roadmap(belief).distances_from(positions)
    stays = np.all(plan.targets == positions, axis=1)
    # the right robot stays, and its link to the left one's target runs through the wall
    assert stays[1] and float(distances.to(1, plan.targets[0][None])[0][0]) > TETHER * transit
    # without the guard the left robot hops along the wall, pulling that link along; with it the
    # pack holds (the link stays as it was, and the stall rules hand over to Algorithm 3)
    assert stays[0] == guard
