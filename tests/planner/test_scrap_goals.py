"""Scrap goals (``planner/goal.py``, ``scrap_goals``): Algorithm 3 passes over frontier goals that see
less than ``scrap_gain`` of a sensor disc while an allowed reachable goal sees that much.

* a pair in an explored room dotted with small unknown patches, the large frontier 220 units off:
  the goal is on the large frontier, where the old choice (largest V / d) took a patch next to it;
* ``pack-paper`` and ``scrap_goals = false`` keep the largest V / d;
* on random rooms (hypothesis) the goal sees ``scrap_gain`` whenever a reachable goal does, and
  a goal is chosen exactly when the old choice chose one (only scraps left: one of them).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.frontier import frontier_goals
from planner.gain import VisibilityGain
from planner.interface import make_planner
from planner.pack import PackPlanner
from planner.round import Round
from planner.spec import PackSpec
from tests.planner.worlds import boxes_world, known_belief

SPEC = PackSpec(comm_range=40.0, sensing_range=10.0, robot_radius=2.0)
CONFIG = PlannerConfig()
POSITIONS = np.array([[60.0, 50.0], [80.0, 50.0]])
PATCHES = [(x, y) for x in range(12, 290, 24) for y in range(12, 95, 24)]


def _room(known_up_to: int, patches: list[tuple[int, int]]) -> BeliefMap:
    """A 400 x 100 open map, known for x < ``known_up_to`` except 5 x 5 patches at ``patches``."""
    occupied = boxes_world(400, 100, [])
    known = np.zeros_like(occupied)
    known[:, :known_up_to] = True
    for x, y in patches:
        known[y : y + 5, x : x + 5] = False
    return known_belief(occupied, known)


def _choose(planner: PackPlanner, belief: BeliefMap) -> bool:
    """Algorithm 3's goal choice from ``POSITIONS``, on a round built as ``PackPlanner.plan`` builds it."""
    roadmap = planner.roadmap(belief)
    gain = VisibilityGain(belief, SPEC.sensing_range)
    round_ = Round(belief, POSITIONS, roadmap, gain, roadmap.distances_from(POSITIONS), node_count=0)
    return planner.goal.choose(round_, int(np.count_nonzero(belief.known)))


def _goal_gain(planner: PackPlanner, belief: BeliefMap) -> float:
    assert planner.goal.point is not None
    return float(VisibilityGain(belief, SPEC.sensing_range)(planner.goal.point[None])[0])


def test_a_pair_goes_to_the_large_frontier_not_the_patch_beside_it() -> None:
    belief = _room(300, PATCHES)
    planner = PackPlanner(CONFIG, SPEC)
    planner.plan(belief, POSITIONS)
    assert planner.goal.point is not None
    assert planner.goal.point[0] >= 295  # the large frontier at x = 300
    assert _goal_gain(planner, belief) >= CONFIG.scrap_gain


def test_the_paper_and_scrap_goals_off_take_the_patch() -> None:
    belief = _room(300, PATCHES)
    paper = make_planner("pack-paper", CONFIG, SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner)
    old = PackPlanner(replace(CONFIG, scrap_goals=False), SPEC)
    old.plan(belief, POSITIONS)
    assert old.goal.point is not None and old.goal.point[0] < 290  # a patch: V / d is largest there
    assert _goal_gain(old, belief) < CONFIG.scrap_gain
    assert _choose(paper, belief)
    assert paper.goal.point is not None and paper.goal.point[0] < 290


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(1, 12), st.sampled_from([300, 400]))
def test_the_goal_sees_scrap_gain_when_any_goal_does(seed, count, known_up_to) -> None:
    rng = np.random.default_rng(seed)
    patches = [(int(rng.integers(5, 290)), int(rng.integers(5, 90))) for _ in range(count)]
    belief = _room(known_up_to, patches)
    new, old = PackPlanner(CONFIG, SPEC), PackPlanner(replace(CONFIG, scrap_goals=False), SPEC)
    assert _choose(new, belief) == _choose(old, belief)
    if new.goal.point is None:
        return
    roadmap = new.roadmap(belief)
    goals = frontier_goals(belief, roadmap, SPEC.sensing_range, CONFIG.min_frontier_cells)
    rich = VisibilityGain(belief, SPEC.sensing_range)(goals.points) >= CONFIG.scrap_gain
    if rich.any():
        assert _goal_gain(new, belief) >= CONFIG.scrap_gain - 1e-9
