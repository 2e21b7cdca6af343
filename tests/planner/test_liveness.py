"""Liveness and honest termination of the pack planner on random worlds (issue #11).

A teleport loop on random box worlds: the robots jump along their planned paths and
stop before a true obstacle, a numpy lidar scans at the end. Every run must end with
the coverage target reached, or with "no reachable frontier" only when that is true: every
cell a robot's footprint can reach in the ground truth is known, so what is left lies
behind gaps too narrow for a robot. And a pack whose known cells stop growing for K =
``stall_iterations`` iterations must change what it does (the DFS hands over to Algorithm 3).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from core.polyline import path_length, point_along
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.interface import NO_REACHABLE_FRONTIER
from planner.pack import PackPlanner
from planner.spec import PackSpec
from tests.planner.worlds import grid_scan, random_boxes

SIZE = 96
RADIUS = 2.0
SENSING = 12.0
COMM = 30.0
TARGET = 0.95
MAX_ITERATIONS = 160
FOOTPRINT_SLACK = 2.0
"""Cells beyond the planner's inflation (radius + clearance + simplification) that the
ground-truth footprint check leaves out, for the rasterised inflated outlines [cells]."""


def _clearance(occupied: np.ndarray) -> np.ndarray:
    """``(H, W)`` distance from each cell centre to the nearest occupied cell or the map's edge."""
    return ndimage.distance_transform_edt(np.pad(~occupied, 1, constant_values=False))[1:-1, 1:-1]


def _jump(clearance: np.ndarray, paths: list[np.ndarray]) -> np.ndarray:
    """Every robot moves along its path on the synchronous schedule; all stop before the
    first sample at which one would touch a true obstacle (the run loop's guard)."""
    lengths = np.array([path_length(path) for path in paths])
    fractions = np.linspace(0.0, 1.0, int(np.ceil(lengths.max(initial=0.0) / 0.5)) + 2)
    stop = 1.0
    for path, length in zip(paths, lengths, strict=True):
        samples = np.array([point_along(path, f * length)[0] for f in fractions])
        cols, rows = np.clip(samples.astype(int), 0, SIZE - 1).T
        room = clearance[rows, cols]
        # the grid clearance is coarse: a robot may go on at the clearance it starts with
        blocked = np.flatnonzero(room < min(RADIUS + 0.75, room[0]) - 1e-9)
        if len(blocked):
            stop = min(stop, fractions[max(blocked[0] - 1, 0)])
    return np.array([point_along(path, stop * length)[0] for path, length in zip(paths, lengths, strict=True)])


def _starts(clearance: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray | None:
    """A compact connected formation around the free cell of greatest clearance."""
    row, col = np.unravel_index(int(np.argmax(clearance)), clearance.shape)
    centre = np.array([col + 0.5, row + 0.5])
    offsets = np.array([(0, 0), (6, 0), (0, 6), (-6, 0), (0, -6), (6, 6)], dtype=float)[:count]
    starts = centre + offsets
    cols, rows = starts.astype(int).T
    if np.any((starts < 4) | (starts > SIZE - 4)) or np.any(clearance[rows, cols] < RADIUS + 2):
        return None
    return starts


def _episode(seed: int, count: int, boxes: int):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=36)
    clearance = _clearance(occupied)
    starts = _starts(clearance, count, rng)
    if starts is None:
        return None
    config = PlannerConfig()
    planner = PackPlanner(config, PackSpec(COMM, SENSING, RADIUS))
    labels, _ = ndimage.label(~occupied)
    cols, rows = starts.astype(int).T
    reachable = labels == labels[rows[0], cols[0]]
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = starts.copy()
    known_before, flat, longest_flat_dfs, termination = None, 0, 0, None
    for _iteration in range(MAX_ITERATIONS):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        known = int(np.count_nonzero(belief.known))
        if np.count_nonzero(belief.known & reachable) >= TARGET * np.count_nonzero(reachable):
            termination = "coverage target reached"
            break
        plan = planner.plan(belief, positions)
        flat = flat + 1 if known_before is not None and known <= known_before else 0
        known_before = known
        if plan.mode == "dfs":
            longest_flat_dfs = max(longest_flat_dfs, flat)
        if plan.termination is not None:
            termination = plan.termination
            break
        positions = _jump(clearance, plan.paths)
    # ground truth: where a robot's centre can go, the planner's inflation included
    inflation = RADIUS + config.clearance + config.simplify_tolerance + FOOTPRINT_SLACK
    roomy, _ = ndimage.label(clearance >= inflation, structure=np.ones((3, 3), dtype=bool))
    start_label = roomy[rows[0], cols[0]]
    footprint = (roomy == start_label) if start_label else np.zeros_like(occupied)
    return termination, belief, footprint, longest_flat_dfs, config


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 9))
def test_no_reachable_frontier_is_said_only_when_true_and_a_flat_dfs_hands_over_after_k(seed, count, boxes):
    result = _episode(seed, count, boxes)
    if result is None:
        return
    termination, belief, footprint, longest_flat_dfs, config = result
    if termination == NO_REACHABLE_FRONTIER:
        unknown = footprint & ~belief.known
        assert not unknown.any(), f"{np.count_nonzero(unknown)} footprint-reachable cells never seen"
    # K: the DFS never goes on for more than K iterations in which the known cells stay flat
    assert longest_flat_dfs <= config.stall_iterations


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 9))
def test_a_refused_plan_is_never_proposed_again_unchanged(seed, count, boxes):
    """With ``refuse_futile``: every other plan is refused (the robots stay where they are, as
    after the trajectory stage's halt); the plan after a refused one is never the same move again, and no plan
    ever has two targets closer than the spacing (or than the two robots already stand)."""
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=36)
    clearance = _clearance(occupied)
    starts = _starts(clearance, count, rng)
    if starts is None:
        return
    planner = PackPlanner(PlannerConfig(refuse_futile=True), PackSpec(COMM, SENSING, RADIUS))
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = starts.copy()
    for _iteration in range(12):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        refused = planner.plan(belief, positions)
        if refused.termination is not None:
            break
        again = planner.plan(belief, positions)  # same map, same positions: the move was refused
        for plan in (refused, again):
            gaps = np.linalg.norm(plan.targets[:, None] - plan.targets[None], axis=2)
            now = np.linalg.norm(positions[:, None] - positions[None], axis=2)
            off = ~np.eye(count, dtype=bool)
            assert np.all(gaps[off] >= np.minimum(planner.min_separation, now[off]) - 1e-9)
        moved = np.abs(refused.targets - positions).max() > 1e-9
        if moved and again.termination is None:
            assert np.abs(again.targets - refused.targets).max() > 1e-9, "a refused move proposed again"
        if again.termination is not None:
            break
        positions = _jump(clearance, again.paths)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 9))
def test_with_refuse_repeats_no_move_is_made_twice_from_one_place_on_one_map(seed, count, boxes):
    """With ``refuse_repeats``: every plan is planned twice on the same map and positions (as
    after a halt that left the pack where it stood); the second is never the first move again,
    and no moving plan ever repeats a move made since the known cells last grew by the memory's
    threshold (the forward move / retreat cycle of the office soak draws)."""
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=36)
    clearance = _clearance(occupied)
    starts = _starts(clearance, count, rng)
    if starts is None:
        return
    config = PlannerConfig(refuse_repeats=True)
    planner = PackPlanner(config, PackSpec(COMM, SENSING, RADIUS))
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = starts.copy()
    threshold = config.gain_threshold * np.pi * SENSING**2
    made: list[tuple[np.ndarray, np.ndarray]] = []
    cleared_at = -np.inf
    for _iteration in range(12):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        known = int(np.count_nonzero(belief.known))
        if known - cleared_at >= threshold:
            made, cleared_at = [], known
        for _attempt in range(2):
            plan = planner.plan(belief, positions)
            if plan.termination is not None:
                return
            if np.abs(plan.targets - positions).max() > 1e-9:
                assert not any(
                    np.abs(start - positions).max() <= 1e-9 and np.abs(end - plan.targets).max() <= 1e-9
                    for start, end in made
                ), "a move made again from the same place on the same map"
                made.append((positions.copy(), plan.targets.copy()))
        positions = _jump(clearance, plan.paths)
