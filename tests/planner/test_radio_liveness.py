"""Safety and liveness of the pack planner under the wall-aware comm models (issue 15).

The teleport loop of ``test_liveness.py`` on random box worlds, with the planner told
``comm_model = "line-of-sight"`` (the path-loss models plan the same way: on the belief's
known-clear cells). Every refined instant of every executed synchronous move must keep the
pack connected under line of sight against the *true* boxes (the planner never saw them
whole), and "no reachable frontier" must only be said when true. Ending every run before
the iteration limit does not hold yet under line of sight: ``test_the_known_stall`` keeps
the case hypothesis found (two robots that hold still in frontier mode for good).
(Planned with the disc instead, 7 of 12 such runs split the pack under line of sight:
the safety test can fail.)
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from core.comm import make_comm_model
from planner.belief import BeliefMap
from planner.config import PackSpec, PlannerConfig
from planner.interface import NO_REACHABLE_FRONTIER
from planner.motion import refined, synchronous_samples
from planner.pack import PackPlanner
from planner.paths import path_length, point_along
from sim.monitor import ConnectivityMonitor
from tests.planner.test_liveness import COMM, FOOTPRINT_SLACK, RADIUS, SENSING, SIZE, TARGET, _clearance, _starts
from tests.planner.worlds import grid_scan, random_boxes

MAX_ITERATIONS = 200


def _stop_fraction(clearance: np.ndarray, paths: list[np.ndarray]) -> float:
    """Where the synchronous move stops before a robot would touch a true obstacle (``_jump``'s rule)."""
    lengths = np.array([path_length(path) for path in paths])
    fractions = np.linspace(0.0, 1.0, int(np.ceil(lengths.max(initial=0.0) / 0.5)) + 2)
    stop = 1.0
    for path, length in zip(paths, lengths, strict=True):
        samples = np.array([point_along(path, f * length)[0] for f in fractions])
        cols, rows = np.clip(samples.astype(int), 0, SIZE - 1).T
        room = clearance[rows, cols]
        blocked = np.flatnonzero(room < min(RADIUS + 0.75, room[0]) - 1e-9)
        if len(blocked):
            stop = min(stop, fractions[max(blocked[0] - 1, 0)])
    return stop


def _episode(seed: int, count: int, boxes: int):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=36)
    clearance = _clearance(occupied)
    starts = _starts(clearance, count, rng)
    if starts is None:
        return None
    rows, cols = np.nonzero(occupied)
    truth = shapely.union_all(shapely.box(cols, rows, cols + 1.0, rows + 1.0))
    monitor = ConnectivityMonitor(make_comm_model("line-of-sight", COMM, truth))
    if monitor.observe(starts) < 0:
        return None  # the start formation itself is split by a wall
    config = PlannerConfig()
    planner = PackPlanner(config, PackSpec(COMM, SENSING, RADIUS, "line-of-sight"))
    labels, _ = ndimage.label(~occupied)
    start_cols, start_rows = starts.astype(int).T
    reachable = labels == labels[start_rows[0], start_cols[0]]
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = starts.copy()
    termination = None
    for _iteration in range(MAX_ITERATIONS):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        if np.count_nonzero(belief.known & reachable) >= TARGET * np.count_nonzero(reachable):
            termination = "coverage target reached"
            break
        plan = planner.plan(belief, positions)
        if plan.termination is not None:
            termination = plan.termination
            break
        stop = _stop_fraction(clearance, plan.paths)
        cut = [point_along(path, stop * path_length(path))[1] for path in plan.paths]
        moving = np.stack(refined(*(synchronous_samples(path) for path in cut)), axis=1)  # (S, N, 2)
        for instant in moving:
            monitor.observe(instant)
        positions = moving[-1].copy()
    inflation = RADIUS + config.clearance + config.simplify_tolerance + FOOTPRINT_SLACK
    roomy, _ = ndimage.label(clearance >= inflation, structure=np.ones((3, 3), dtype=bool))
    start_label = roomy[start_rows[0], start_cols[0]]
    footprint = (roomy == start_label) if start_label else np.zeros_like(occupied)
    return termination, belief, footprint, monitor


@pytest.mark.slow
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 9))
def test_line_of_sight_planning_keeps_true_links_and_ends_honestly(seed, count, boxes):
    result = _episode(seed, count, boxes)
    if result is None:
        return
    termination, belief, footprint, monitor = result
    assert monitor.violations == 0, f"the pack was split by a true wall at {monitor.violations} instants"
    # "no reachable frontier" must be true (as in test_liveness); that every run ends before
    # the iteration limit does NOT hold yet: see the known stall below
    if termination == NO_REACHABLE_FRONTIER:
        unknown = footprint & ~belief.known
        assert not unknown.any(), f"{np.count_nonzero(unknown)} footprint-reachable cells never seen"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known liveness gap under line of sight (issue 15): the pack holds still "
                   "in frontier mode, cycling chain / gather plans that move nobody, at 65 % of its footprint")
def test_the_known_stall():
    result = _episode(221, 2, 5)
    assert result is not None
    termination, _, _, monitor = result
    assert monitor.violations == 0
    assert termination is not None, "the pack ran out of iterations"
