"""``planner/walkback.py``: walking a move back robot by robot keeps every link and the spacing,
and walks someone at least ``MIN_STEP`` along their way back (random packs, random ways back)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from core.polyline import path_length
from planner.convoy import MIN_STEP
from planner.motion import closest_approach, longest_gap
from planner.walkback import split_back

TRANSIT = 30.0
SEPARATION = 3.0


def _pack(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    """A chain of robots, each within the transit range of the one before, and its tree."""
    positions = [rng.uniform(0, 100, 2)]
    while len(positions) < count:
        step = rng.normal(size=2)
        candidate = positions[-1] + step / np.linalg.norm(step) * rng.uniform(SEPARATION, TRANSIT)
        if min(np.linalg.norm(candidate - p) for p in positions) >= SEPARATION:
            positions.append(candidate)
    edges = np.array([(k - 1, k) for k in range(1, count)], dtype=np.int64).reshape(-1, 2)
    return np.array(positions), edges


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 6))
def test_a_split_step_keeps_links_and_spacing_and_walks_someone(seed: int, count: int) -> None:
    rng = np.random.default_rng(seed)
    positions, edges = _pack(rng, count)
    ways = []
    for here in positions:
        if rng.random() < 0.2:
            ways.append(here[None].copy())  # already back
            continue
        corners = here + np.cumsum(rng.normal(0, 15, (int(rng.integers(1, 4)), 2)), axis=0)
        ways.append(np.vstack([here[None], corners]))
    move = split_back(positions, ways, TRANSIT, SEPARATION)
    if move is None:
        # nobody can walk even a quarter of the way alone: check the quarter step of each robot
        for robot, way in enumerate(ways):
            if path_length(way) * 0.25 < MIN_STEP:
                continue
            alone = [way if i == robot else positions[i][None] for i in range(count)]
            assert split_back(positions, alone, TRANSIT, SEPARATION) is None
        return
    now = np.linalg.norm(positions[:, None] - positions[None], axis=2)
    assert len(move.edges) == count - 1
    assert connected_components(coo_matrix((np.ones(count - 1), move.edges.T), (count, count)))[0] == 1
    # exactly, at every instant of the synchronous schedule (the stage cuts at the first one)
    for up, down in move.edges:
        link = longest_gap(move.paths[up], move.paths[down])
        assert link <= max(TRANSIT, now[up, down]) + 1e-6, "a split step stretched a link"
    for i in range(count):
        for j in range(i + 1, count):
            gap = closest_approach(move.paths[i], move.paths[j])
            assert gap >= min(SEPARATION, now[i, j]) - 1e-6, "a split step brought two robots too close"
    walked = [path_length(path) for path in move.paths]
    assert max(walked) >= MIN_STEP - 1e-9, "a split step walked nobody"
    for robot, path in enumerate(move.paths):
        way = ways[robot]
        assert np.allclose(path[0], positions[robot])
        # each robot walks a piece of its own way back, from its start
        assert walked[robot] <= path_length(way) + 1e-9
        assert np.allclose(path[:-1], way[: len(path) - 1])


def test_a_link_that_passes_the_range_between_two_samples_is_refused() -> None:
    """Dense 5200 (issue #11, the eighth session): a link 0.2 under the transit range grew past it
    for the first 0.7 % of a walk back, between the synchronous samples 0 and 1, so the sampled test
    passed it and the trajectory stage cut the step before anyone moved, three times in a row."""
    standing = np.array([0.0, 0.0])
    arc = [(TRANSIT - 0.2) * np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0.02, np.pi / 2, 12)]
    way = np.vstack([[TRANSIT - 0.2, 0.0], [TRANSIT + 0.1, 0.0], *arc])  # out past the range, then round
    positions = np.array([standing, way[0]])
    from planner.motion import synchronous_samples_of

    samples = synchronous_samples_of([standing[None], way])
    assert np.linalg.norm(samples[1] - samples[0], axis=1).max() <= TRANSIT  # the samples miss it
    assert longest_gap(standing[None], way) > TRANSIT
    move = split_back(positions, [standing[None], way], TRANSIT, SEPARATION)
    assert move is None or longest_gap(move.paths[0], move.paths[1]) <= TRANSIT + 1e-9


def test_a_step_back_keeps_a_tree_that_holds_where_it_heads_not_the_tree_of_now() -> None:
    """Soak 5 draw 23 (dense 8476) in small: robot 1 walks back to where it stood on the other side
    of robot 0. The tree of now (0-1, 1-2) would stretch 1-2 to 48.4 there, so the step used to be
    cut to a quarter, and to a quarter of what was left on the next call, for ever; the tree
    0-1, 0-2 holds over the whole step (issue #11)."""
    positions = np.array([[0.0, 0.0], [5.0, 0.0], [28.0, 0.0]])
    ways = [positions[0][None], np.array([[5.0, 0.0], [5.0, 6.0], [-20.0, 6.0]]), positions[2][None]]
    move = split_back(positions, ways, TRANSIT, SEPARATION)
    assert move is not None
    assert np.allclose(move.targets[1], [-20.0, 6.0])
    assert sorted(map(sorted, move.edges.tolist())) == [[0, 1], [0, 2]]


def test_a_robot_refused_alone_walks_once_its_neighbour_walks() -> None:
    """Robot 0 at the range of robot 1 cannot walk away from it alone, and robot 2 (at the range of
    robot 1, heading away) keeps the whole pack from stepping at once; once robot 1 has walked a
    quarter of its way, a second pass over the robots lets robot 0 walk a quarter of its own
    (one pass, robot order, left it standing)."""
    positions = np.array([[0.0, 0.0], [29.0, 0.0], [29.0, 29.0]])
    ways = [
        np.array([[0.0, 0.0], [-20.0, 0.0]]),
        np.array([[29.0, 0.0], [9.0, 0.0]]),
        np.array([[29.0, 29.0], [29.0, 89.0]]),
    ]
    move = split_back(positions, ways, TRANSIT, SEPARATION)
    assert move is not None
    assert np.allclose(move.targets, [[-5.0, 0.0], [24.0, 0.0], [29.0, 29.0]])
