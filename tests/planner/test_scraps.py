"""The scrap rule (``PackPlanner._scraps``, ``scrap_gain``): a DFS hop whose moved robots together see
less than ``scrap_gain`` of a sensor disc hands over to Algorithm 3.

* a pair in an explored room dotted with small unknown patches (the best candidate sees more than
  ``gain_threshold``, so the paper's rule keeps hopping) leaves them for the large frontier: its plan
  is not a DFS plan, and every link of it is within the link range at the targets;
* ``pack-paper`` and ``scrap_gain = 0`` keep the paper's DFS there.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.gain import VisibilityGain
from planner.interface import make_planner
from planner.pack import PackPlanner
from planner.spec import PackSpec
from tests.planner.worlds import boxes_world, known_belief

SPEC = PackSpec(comm_range=40.0, sensing_range=10.0, robot_radius=2.0)
CONFIG = PlannerConfig()
POSITIONS = np.array([[60.0, 50.0], [80.0, 50.0]])


def _scrap_room() -> BeliefMap:
    """A 300 x 100 open map, known for x < 200 except 3 x 3 patches every 24 units (the scraps)."""
    occupied = boxes_world(300, 100, [])
    known = np.zeros_like(occupied)
    known[:, :200] = True
    for x in range(12, 190, 24):
        for y in range(12, 95, 24):
            known[y : y + 3, x : x + 3] = False
    return known_belief(occupied, known)


def test_the_paper_rule_would_hop_on_scraps_here() -> None:
    belief = _scrap_room()
    gain = VisibilityGain(belief, SPEC.sensing_range)
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = POSITIONS[0] + 40.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    assert gain(ring).max() >= CONFIG.gain_threshold  # the paper's DFS goes on


def test_a_pair_leaves_scraps_for_the_frontier() -> None:
    belief = _scrap_room()
    planner = PackPlanner(CONFIG, SPEC)
    plan = planner.plan(belief, POSITIONS)
    assert planner.motion != "dfs"
    assert planner.goal.point is not None
    for a, b in plan.tree_edges:
        assert np.linalg.norm(plan.targets[a] - plan.targets[b]) <= plan.link_range + 1e-9


def test_the_paper_and_scrap_gain_off_keep_the_dfs() -> None:
    belief = _scrap_room()
    paper = make_planner("pack-paper", CONFIG, SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner)
    for planner in (PackPlanner(replace(CONFIG, scrap_gain=0.0), SPEC), paper):
        planner.plan(belief, POSITIONS)
        assert planner.motion == "dfs"
