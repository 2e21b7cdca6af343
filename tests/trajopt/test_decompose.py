"""trajopt/decompose.py: the paper's solve order and the pair-then-neighbours timing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajopt import SolveFailure, Trajectory, check_trajectory, path_deviation, solve_decomposed, solve_order
from trajopt.nlp import solve_joint_state
from trajopt.random_problems import random_move, random_tree

TRANSIT_RANGE, MAX_SPEED, SEPARATION = 35.0, 1.0, 2.0
LIMITS = dict(transit_range=TRANSIT_RANGE, max_speed=MAX_SPEED, min_separation=SEPARATION)


# ---- the order (paper section II-D) ----


def test_a_chain_starts_at_its_best_linked_pair() -> None:
    # Degrees 1, 2, 2, 1: the hub is robot 1 (lowest index of the best linked), its partner 2.
    order = solve_order(4, np.array([[0, 1], [1, 2], [2, 3]]))
    assert order == [(1, -1), (2, 1), (0, 1), (3, 2)]


def test_a_star_starts_at_its_centre() -> None:
    order = solve_order(5, np.array([[3, 0], [3, 1], [3, 2], [3, 4]]))
    assert order[0] == (3, -1)
    assert sorted(order[1:]) == [(0, 3), (1, 3), (2, 3), (4, 3)]


def test_a_forest_starts_a_new_hub_per_component() -> None:
    assert solve_order(3, np.array([[0, 1]])) == [(0, -1), (1, 0), (2, -1)]
    assert solve_order(1, np.empty((0, 2), dtype=np.int64)) == [(0, -1)]


@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(1, 20))
def test_every_robot_comes_once_after_a_solved_tree_neighbour(seed: int, robots: int) -> None:
    edges = random_tree(robots, np.random.default_rng(seed))
    links = {frozenset(map(int, edge)) for edge in edges}
    order = solve_order(robots, edges)
    assert sorted(robot for robot, _ in order) == list(range(robots))
    degree = np.bincount(edges.ravel(), minlength=robots)
    hub, parent = order[0]
    assert parent == -1 and degree[hub] == degree.max()
    solved = {hub}
    for robot, neighbour in order[1:]:
        assert neighbour in solved and frozenset((robot, neighbour)) in links  # one tree: no second hub
        solved.add(robot)


# ---- the timing ----


def test_the_hub_pair_keeps_its_own_joint_solution() -> None:
    # Later robots may only stretch the knot durations, never move a solved robot's knots.
    move = random_move(5, 2, np.random.default_rng(11))
    trajectory = solve_decomposed(move.paths, move.tree_edges, **LIMITS, intervals=4)
    assert isinstance(trajectory, Trajectory)
    (hub, _), (partner, _) = solve_order(5, move.tree_edges)[:2]
    pair = solve_joint_state([move.paths[hub], move.paths[partner]], np.array([[0, 1]]), **LIMITS, intervals=4)
    assert not isinstance(pair, SolveFailure)
    np.testing.assert_allclose(trajectory.positions[:, [hub, partner]], pair[0].positions, atol=1e-6)
    assert trajectory.duration >= pair[0].duration - 1e-9


def test_a_robot_without_links_goes_at_full_speed() -> None:
    paths = [np.array([[0.0, 0.0], [12.0, 0.0]]), np.array([[50.0, 50.0], [50.0, 60.0]])]
    trajectory = solve_decomposed(paths, np.empty((0, 2), dtype=np.int64), **LIMITS, intervals=2)
    assert isinstance(trajectory, Trajectory)
    assert trajectory.duration == pytest.approx(12.0, rel=1e-9)
    np.testing.assert_allclose(trajectory.positions[-1], [[12.0, 0.0], [50.0, 60.0]])


def test_a_child_that_cannot_keep_its_link_names_itself() -> None:
    # Robot 2 must go out to 80 and back; its solved parent (1) cannot follow far enough.
    paths = [np.array([[0.0, 0.0]]), np.array([[0.0, 5.0]]), np.array([[5.0, 5.0], [5.0, 80.0], [5.0, 5.0]])]
    failure = solve_decomposed(paths, np.array([[0, 1], [1, 2]]), **LIMITS, intervals=4)
    assert isinstance(failure, SolveFailure)
    assert failure.stage == "decomposed: robot 2"


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(2, 7), segments=st.integers(1, 3))
def test_random_moves_keep_links_separation_and_paths(seed: int, robots: int, segments: int) -> None:
    move = random_move(robots, segments, np.random.default_rng(seed))
    trajectory = solve_decomposed(move.paths, move.tree_edges, **LIMITS, intervals=2 * segments)
    assert isinstance(trajectory, Trajectory)
    verdict = check_trajectory(
        trajectory, move.tree_edges, transit_range=TRANSIT_RANGE, min_separation=SEPARATION, max_speed=MAX_SPEED
    )
    assert verdict.ok
    assert path_deviation(trajectory, move.paths) < 1e-6
    np.testing.assert_allclose(trajectory.positions[-1], move.targets)
