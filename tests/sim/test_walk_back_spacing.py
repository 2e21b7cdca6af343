"""A walk back of the liveness fallback to a recorded start where two robots stood a hair under the
spacing (tracking error) is carried out by the trajectory stage (``PackPlan.min_separation``,
``sim/guard.move_min_separation``).

Seen on a map_saver office (N 6, R_c 25): the stage measured the spacing from where the robots
stood, refused the step at once ("targets too close: robots (3, 5) are 4.94985 < min_separation 5"),
the fallback idled, handed back, started again: coverage flat for 250 iterations.
"""

from __future__ import annotations

from dataclasses import replace
from unittest.mock import patch

import numpy as np
from scipy.spatial.distance import pdist

from planner.belief import FREE, UNKNOWN, BeliefMap
from planner.config import PlannerConfig
from planner.pack import PackPlanner
from planner.rewind import _Move
from planner.spec import PackSpec
from sim.guard import move_min_separation, move_transit_range
from trajopt.plan import plan_motion

SIZE = 96
RADIUS = 2.0
COMM = 30.0
SENSING = 12.0
SPEED = 1.0

START = np.array([[40.0, 40.0], [44.95, 40.0], [40.0, 50.0]])
"""Where the recorded move started: robots 0 and 1 stood 4.95 apart (the spacing is 5)."""
NOW = np.array([[48.0, 40.0], [53.0, 40.0], [48.0, 50.0]])
"""Where the move brought them: every pair at least the spacing apart."""


def _walk_back():
    """The fallback's plan from ``NOW`` (no chain forms: it walks the recorded move back) and its planner."""
    planner = PackPlanner(PlannerConfig(rewind_after=1), PackSpec(COMM, SENSING, RADIUS))
    cells = np.full((SIZE, SIZE), UNKNOWN, dtype=np.uint8)
    cells[:, :70] = FREE  # a frontier at x = 70 for the fallback's goal
    paths = [np.array([start, now]) for start, now in zip(START, NOW, strict=True)]
    rewind = planner.rewind
    rewind._moves = [_Move(START.copy(), paths, np.array([[0, 1], [0, 2]], dtype=np.int64))]
    rewind.phase = "rewind"
    with patch("planner.rewind.convoy_chain", return_value=None):
        plan = planner.plan(BeliefMap(cells), NOW)
    assert planner.motion == "rewind" and np.allclose(plan.targets, START)
    return plan, planner


def _timed(plan, planner, min_separation: float):
    ranges = planner.placement.ranges
    return plan_motion(
        NOW, list(plan.paths), plan.tree_edges, transit_range=move_transit_range(plan, NOW, ranges),
        max_speed=SPEED, min_separation=min_separation, model=planner.comm_model,
    )  # fmt: skip


def test_the_stage_carries_out_a_walk_back_to_a_start_where_a_pair_stood_under_the_spacing():
    plan, planner = _walk_back()
    ranges = planner.placement.ranges
    assert ranges.min_separation == 5.0 and plan.min_separation is not None
    assert abs(plan.min_separation - 4.95) < 1e-9
    # the stage's spacing measured from now alone refuses the targets at once (the old behaviour)
    refused = _timed(plan, planner, move_min_separation(NOW, ranges))
    assert refused.failure is not None and "targets too close" in refused.failure.reason
    # with the plan's recorded gap the step is carried out to the start, every pair kept that far apart
    spacing = move_min_separation(NOW, ranges, plan, RADIUS)
    assert 2 * RADIUS < spacing < ranges.min_separation
    motion = _timed(plan, planner, spacing)
    assert motion.failure is None, motion.failure
    assert np.allclose(motion.trajectory.positions[-1], START, atol=1e-6)
    closest = min(float(pdist(points).min()) for points in motion.trajectory.positions)
    assert closest >= 4.95 - 1e-5


def test_the_stage_never_keeps_less_than_two_radii_and_other_plans_keep_the_spacing():
    plan, planner = _walk_back()
    ranges = planner.placement.ranges
    # footprints of RADIUS would overlap below 2 * RADIUS: that much is never granted
    assert move_min_separation(NOW, ranges, replace(plan, min_separation=3.0), RADIUS) == 2 * RADIUS
    # a plan that asks nothing (every plan but such a walk back), or no less than the spacing: the old rule
    before = move_min_separation(NOW, ranges)  # the spacing, or the closest pair now if closer
    assert move_min_separation(NOW, ranges, replace(plan, min_separation=None), RADIUS) == before
    assert move_min_separation(NOW, ranges, replace(plan, min_separation=7.0), RADIUS) == before
    # robots that stand closer now still lower it, as before
    close = NOW.copy()
    close[1, 0] = 52.5
    assert abs(move_min_separation(close, ranges, None, RADIUS) - (4.5 - 1e-6)) < 1e-12
