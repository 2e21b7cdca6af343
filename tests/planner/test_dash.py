"""The dash (planner/dash.py): over explored ground the convoy goes in one move to where there is something to see.

* in a known corridor with the frontier far ahead, the pack's frontier plan is one dash that
  advances more than one hop; no robot's path passes a point (at the route's samples) whose
  visibility gain reaches ``gain_threshold`` before its end, the head's target sees that much,
  and every chain link stays within the transit range at every synchronous sample;
* with ``dash_to = "goal"`` (the default) the same dash goes on to the frontier goal itself (or,
  when the convoy cannot go all the way in one move, keeps the promises of ``"gain"``);
* on random box worlds known up to a column, a dash keeps the same promises (hypothesis);
* ``pack-paper`` and ``dash = false`` keep the paper's one hop.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.polyline import path_length
from planner.config import PlannerConfig
from planner.dash import SAMPLES_PER_RANGE, sample_arcs
from planner.gain import VisibilityGain
from planner.interface import make_planner
from planner.motion import synchronous_samples
from planner.pack import PackPlanner
from planner.spec import PackSpec
from tests.planner.worlds import boxes_world, known_belief, random_boxes

SPEC = PackSpec(comm_range=30.0, sensing_range=10.0, robot_radius=2.0)
CONFIG = PlannerConfig()


def _corridor(known_up_to: int) -> tuple[np.ndarray, np.ndarray]:
    """A 300 x 40 map with a 24-wide corridor along y = 8..32, known for x < ``known_up_to``."""
    occupied = boxes_world(300, 40, [(0, 0, 300, 8), (0, 32, 300, 40)])
    known = np.zeros_like(occupied)
    known[:, :known_up_to] = True
    return occupied, known


def _check_dash(planner: PackPlanner, belief, positions: np.ndarray, plan) -> None:
    """The dash's promises (module docstring)."""
    gain = VisibilityGain(belief, SPEC.sensing_range)
    threshold = planner.config.gain_threshold
    spacing = SPEC.sensing_range / SAMPLES_PER_RANGE
    step = max(path_length(path) for path in plan.paths)
    assert step > planner.step_radius
    goal = planner.goal.point
    whole = goal is not None and np.linalg.norm(plan.targets - goal, axis=1).min() <= 1e-6
    if planner.config.dash_to == "gain" or not whole:  # a goal dash that cannot go all the way stops as "gain"
        for path in plan.paths:  # no scan on the way would have seen anything
            arcs, points = sample_arcs(path, spacing, np.inf)
            assert np.all(gain(points[arcs < path_length(path) - spacing]) < threshold)
    head = int(np.argmax([np.linalg.norm(p[-1] - p[0]) for p in plan.paths]))
    samples = np.stack([synchronous_samples(path) for path in plan.paths])
    for a, b in plan.tree_edges:
        assert np.linalg.norm(samples[a] - samples[b], axis=1).max() <= planner.transit_range + 1e-6
    gaps = np.linalg.norm(plan.targets[:, None] - plan.targets[None], axis=2) + np.eye(len(positions)) * 1e9
    assert gaps.min() >= planner.min_separation - 1e-6
    assert len(plan.paths[head]) >= 2


def test_a_pack_in_a_known_corridor_dashes_to_where_it_sees_something():
    occupied, known = _corridor(260)
    belief = known_belief(occupied, known)
    positions = np.array([[20.0, 20.0], [35.0, 16.0], [50.0, 22.0]])
    planner = PackPlanner(replace(CONFIG, dash_to="gain"), SPEC)
    plan = planner.plan(belief, positions)
    assert planner.motion == "dash"
    _check_dash(planner, belief, positions, plan)
    # it ends near the frontier, far beyond one hop: one iteration instead of about seven
    assert plan.targets[:, 0].max() > 260 - 2 * SPEC.sensing_range
    assert VisibilityGain(belief, SPEC.sensing_range)(plan.targets).max() >= CONFIG.gain_threshold


def test_a_pack_in_a_known_corridor_dashes_to_its_goal():
    occupied, known = _corridor(260)
    belief = known_belief(occupied, known)
    positions = np.array([[20.0, 20.0], [35.0, 16.0], [50.0, 22.0]])
    planner = PackPlanner(CONFIG, SPEC)
    assert CONFIG.dash_to == "goal"
    plan = planner.plan(belief, positions)
    assert planner.motion == "dash"
    _check_dash(planner, belief, positions, plan)
    # the whole trip in one move: the head stands on the goal (where "gain" stops short of it)
    goal = planner.goal.point
    assert goal is not None
    assert np.linalg.norm(plan.targets - goal, axis=1).min() <= 1e-6


def test_the_paper_and_dash_off_keep_one_hop():
    occupied, known = _corridor(260)
    belief = known_belief(occupied, known)
    positions = np.array([[20.0, 20.0], [35.0, 16.0], [50.0, 22.0]])
    for planner in (PackPlanner(replace(CONFIG, dash=False), SPEC),
                    make_planner("pack-paper", CONFIG, SPEC, np.random.default_rng(0))):  # fmt: skip
        plan = planner.plan(belief, positions)
        assert planner.motion != "dash"
        assert max(path_length(path) for path in plan.paths) <= 2 * planner.step_radius


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(0, 6), st.integers(140, 200), st.sampled_from(["gain", "goal"]))
def test_a_dash_sees_nothing_on_the_way_and_keeps_every_link(seed, boxes, known_up_to, dash_to):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 240, 60, boxes, size=20)
    occupied[:, :40] = False  # the pack's start is open
    known = np.zeros_like(occupied)
    known[:, :known_up_to] = True
    belief = known_belief(occupied, known)
    positions = np.array([[10.0, 30.0], [24.0, 26.0], [36.0, 34.0]])
    planner = PackPlanner(replace(CONFIG, dash_to=dash_to), SPEC)
    plan = planner.plan(belief, positions)
    if planner.motion == "dash":
        _check_dash(planner, belief, positions, plan)
