"""The convoy's promises (planner/convoy.py, the merge planner/merge.py), on random box worlds the pack knows.

* a convoy move keeps every chain link within its path gap (<= the range it was built
  with) at every synchronous sample, keeps the spacing, and brings the leader closer to
  its goal by the step;
* a gather move keeps every tree link within the range and brings the leaves in;
* a merge move (a path group walks to another, keeping one radio bridge) keeps every tree
  link within the range at every sample, spans the pack, keeps the spacing, and moves;
* every path is clear of the inflated known obstacles.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from core.comm import make_comm_model
from core.polyline import path_length
from planner.convoy import MIN_STEP, best_chain, convoy_move, gather_move
from planner.merge import merge_move
from planner.motion import synchronous_samples
from planner.paths import build_roadmap
from tests.planner.worlds import boxes_world, known_belief, random_boxes

RADIUS, CLEARANCE = 2.0, 1.0
SPACING = 2 * RADIUS + CLEARANCE
LINK = 31.5


def _pack(rng: np.random.Generator, roadmap, count: int) -> np.ndarray | None:
    """``count`` robots, each within ``LINK`` and in plain sight of an earlier one, spaced."""
    free = np.argwhere(np.ones((96, 96), dtype=bool))[:, ::-1] + 0.5
    free = free[roadmap.is_clear(free)]
    if len(free) == 0:
        return None
    placed = [free[rng.integers(len(free))]]
    for _ in range(count - 1):
        for _attempt in range(200):
            anchor = placed[rng.integers(len(placed))]
            point = anchor + rng.uniform(-LINK, LINK, size=2)
            if np.linalg.norm(point - anchor) > LINK or not roadmap.is_clear(point[None])[0]:
                continue
            if np.min(np.linalg.norm(np.asarray(placed) - point, axis=1)) < SPACING:
                continue
            if roadmap.segments_clear(anchor[None], point[None])[0]:
                placed.append(point)
                break
        else:
            return None
    return np.asarray(placed)


def _samples(paths):
    return np.stack([synchronous_samples(path) for path in paths])  # (N, S, 2)


def _clear(roadmap, path) -> bool:
    path = np.asarray(path).reshape(-1, 2)
    return len(path) < 2 or bool(roadmap.segments_clear(path[:-1], path[1:]).all())


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 6), st.integers(0, 8))
def test_a_convoy_move_keeps_every_link_within_its_gap_and_makes_progress(seed, count, boxes):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 96, 96, boxes, size=30)
    belief = known_belief(occupied)
    roadmap = build_roadmap(belief, RADIUS + CLEARANCE, RADIUS)
    positions = _pack(rng, roadmap, count)
    if positions is None:
        return
    distances = roadmap.distances_from(positions)
    goal = rng.uniform(RADIUS + 1, 96 - RADIUS - 1, size=2)
    if not roadmap.is_clear(goal[None])[0]:
        return
    before = distances.to(0, goal[None])[0][0]
    if not np.isfinite(before) or before < 1.0:
        return
    chain = best_chain(positions, distances, 0, goal, LINK)
    move = convoy_move(chain, 20.0, SPACING, positions)
    if move is None:
        return
    samples = _samples(move.paths)
    for (ahead, behind), gap in zip(move.edges, chain.gaps[1:], strict=True):
        link = np.linalg.norm(samples[ahead] - samples[behind], axis=1)
        assert link.max() <= gap + 1e-6 <= LINK + 2e-6
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=3)
    np.einsum("iis->is", gaps)[:] = np.inf
    assert np.all(gaps.min(axis=2) >= np.minimum(SPACING, gaps[..., 0]) - 1e-6)
    assert all(_clear(roadmap, path) for path in move.paths)
    # every robot advances the same arc length; the head gets that much closer to the goal
    lengths = [path_length(path) for path in move.paths if len(path) > 1]
    assert np.allclose(lengths, move.step)
    head = chain.order[0]
    after = roadmap.distances_from(move.targets).to(head, goal[None])[0][0]
    assert after <= path_length(chain.trails[0]) - move.step + 1e-6


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 6), st.integers(0, 8))
def test_a_gather_move_keeps_every_link_within_the_range(seed, count, boxes):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 96, 96, boxes, size=30)
    roadmap = build_roadmap(known_belief(occupied), RADIUS + CLEARANCE, RADIUS)
    positions = _pack(rng, roadmap, count)
    if positions is None:
        return
    move = gather_move(positions, roadmap.distances_from(positions), 0, LINK, SPACING)
    if move is None:
        return
    samples = _samples(move.paths)
    for parent, child in move.edges:
        link = np.linalg.norm(samples[parent] - samples[child], axis=1)
        assert link.max() <= LINK + 1e-6
        assert link[-1] <= link[0] + 1e-6 or link[-1] <= SPACING + 1e-6  # the leaf came in
    assert all(_clear(roadmap, path) for path in move.paths)


def _radio_pack(rng: np.random.Generator, roadmap, count: int) -> np.ndarray | None:
    """``count`` spaced robots, each within ``LINK`` of an earlier one, walls between them allowed."""
    free = np.argwhere(np.ones((96, 96), dtype=bool))[:, ::-1] + 0.5
    free = free[roadmap.is_clear(free)]
    if len(free) == 0:
        return None
    placed = [free[rng.integers(len(free))]]
    for _ in range(count - 1):
        for _attempt in range(200):
            anchor = placed[rng.integers(len(placed))]
            point = anchor + rng.uniform(-LINK, LINK, size=2)
            if np.linalg.norm(point - anchor) > LINK or not roadmap.is_clear(point[None])[0]:
                continue
            if np.min(np.linalg.norm(np.asarray(placed) - point, axis=1)) >= SPACING:
                placed.append(point)
                break
        else:
            return None
    return np.asarray(placed)


def _check_merge(roadmap, positions, move) -> None:
    """Every tree link within LINK at every sample, the tree spans the pack, spacing kept, paths clear."""
    count = len(positions)
    samples = _samples(move.paths)
    assert len(move.edges) == count - 1
    assert connected_components(
        coo_matrix((np.ones(len(move.edges)), (move.edges[:, 0], move.edges[:, 1])), shape=(count, count)),
        directed=False,
    )[0] == 1
    for parent, child in move.edges:
        assert np.linalg.norm(samples[parent] - samples[child], axis=1).max() <= LINK + 1e-6
    for i in range(count):
        for j in range(i + 1, count):
            gaps = np.linalg.norm(samples[i] - samples[j], axis=1)
            assert gaps.min() >= min(SPACING, gaps[0]) - 1e-6
    assert all(_clear(roadmap, path) for path in move.paths)
    assert max(path_length(path) for path in move.paths) >= MIN_STEP


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 6), st.integers(0, 8))
def test_a_merge_move_keeps_every_link_within_the_range(seed, count, boxes):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 96, 96, boxes, size=30)
    roadmap = build_roadmap(known_belief(occupied), RADIUS + CLEARANCE, RADIUS)
    positions = _radio_pack(rng, roadmap, count)
    if positions is None:
        return
    move = merge_move(positions, roadmap.distances_from(positions), LINK, 20.0, SPACING, make_comm_model("disc", 35.0))
    if move is not None:
        _check_merge(roadmap, positions, move)


def test_a_pack_split_by_a_wall_merges_along_the_corridor():
    """Two robots in a corridor below a wall, linked through it to two in the room above (the
    office wedge of issue #11): no path of LINK joins the groups, so neither a chain nor a gather
    holds them; the merge walks the corridor pair toward the room's door, keeping a bridge."""
    occupied = boxes_world(120, 60, [(0, 28, 100, 30)])  # a wall from x 0 to 100; the door is x > 100
    roadmap = build_roadmap(known_belief(occupied), RADIUS + CLEARANCE, RADIUS)
    positions = np.array([[60.0, 40.0], [80.0, 40.0], [60.0, 18.0], [40.0, 18.0]])
    distances = roadmap.distances_from(positions)
    assert gather_move(positions, distances, 0, LINK, SPACING) is None
    move = merge_move(positions, distances, LINK, 20.0, SPACING, make_comm_model("disc", 35.0))
    assert move is not None
    _check_merge(roadmap, positions, move)
    before = distances.to_all(positions)[0]
    after = roadmap.distances_from(move.targets).to_all(move.targets)[0]
    assert np.min(np.minimum(after, after.T)[:2, 2:]) < np.min(np.minimum(before, before.T)[:2, 2:])
