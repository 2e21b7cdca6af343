"""trajopt/nlp.py: the joint timing NLP and its helpers, one promise at a time."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajopt import SolveFailure, Trajectory, check_trajectory, path_deviation, synchronous_trajectory
from trajopt.nlp import (
    interval_count,
    pair_closest_approach,
    separating_guess,
    separation_rows,
    slot_count,
    solve_joint,
    solve_joint_state,
    speed_bound_durations,
)
from trajopt.random_problems import random_move
from trajopt.types import SolverState

TRANSIT_RANGE, MAX_SPEED, SEPARATION = 35.0, 1.0, 2.0
LIMITS = dict(transit_range=TRANSIT_RANGE, max_speed=MAX_SPEED, min_separation=SEPARATION)


def check(trajectory: Trajectory, edges: np.ndarray):
    return check_trajectory(
        trajectory, edges, transit_range=TRANSIT_RANGE, min_separation=SEPARATION, max_speed=MAX_SPEED
    )


def path_length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


# ---- helpers ----


@given(st.integers(0, 5000))
def test_slot_count_is_the_next_power_of_two(pairs: int) -> None:
    slots = slot_count(pairs)
    if pairs == 0:
        assert slots == 0
    else:
        assert pairs <= slots < 2 * pairs and slots & (slots - 1) == 0


def test_interval_count_follows_the_longest_path() -> None:
    paths = [np.array([[0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 1.0]])]
    assert interval_count(paths, 2) == 6
    assert interval_count([np.array([[0.0, 0.0]])], 3) == 3  # a pack that stays still gets one segment's worth


def test_separation_rows_select_each_pair_and_leave_spare_slots_trivial() -> None:
    selection, radius = separation_rows(4, [(0, 2), (1, 3), (2, 3)], slot_count(3), 2.5)
    assert selection.shape == (4, 4)
    np.testing.assert_array_equal(selection[:3], [[1, 0, -1, 0], [0, 1, 0, -1], [0, 0, 1, -1]])
    np.testing.assert_array_equal(selection[3], 0.0)
    np.testing.assert_array_equal(radius, [2.5, 2.5, 2.5, -1.0])  # n . 0 >= -1 holds for any |n| <= 1


def test_separating_guess_points_along_the_mean_gap_and_never_divides_by_zero() -> None:
    difference_x = np.array([[3.0, 3.0, 0.0], [1.0, -1.0, 0.0]])
    difference_y = np.array([[4.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    normal_x, normal_y = separating_guess(difference_x, difference_y)
    assert normal_x.shape == normal_y.shape == (2, 2)
    np.testing.assert_allclose(np.hypot(normal_x, normal_y), 1.0)
    np.testing.assert_allclose([normal_x[0, 0], normal_y[0, 0]], [0.6, 0.8])
    np.testing.assert_allclose([normal_x[1, 0], normal_y[1, 0]], [1.0, 0.0])  # zero mean gap: any unit vector


def test_speed_bound_durations_let_the_fastest_robot_go_at_max_speed() -> None:
    progress = np.array([[0.0, 2.0, 2.0, 5.0], [0.0, 1.0, 4.0, 4.0]])
    np.testing.assert_allclose(speed_bound_durations(progress, 2.0), [1.0, 1.5, 1.5])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(2, 5), knots=st.integers(1, 5))
def test_pair_closest_approach_is_exact_for_piecewise_linear_motion(seed: int, robots: int, knots: int) -> None:
    rng = np.random.default_rng(seed)
    trajectory = Trajectory(np.cumsum(rng.uniform(0.1, 2.0, knots)) - 0.1, rng.uniform(-10, 10, (knots, robots, 2)))
    trajectory = Trajectory(trajectory.times - trajectory.times[0], trajectory.positions)
    closest = pair_closest_approach(trajectory)
    dense = trajectory.positions_at(np.linspace(0.0, trajectory.duration, 20001))
    for first in range(robots):
        for second in range(first + 1, robots):
            sampled = np.linalg.norm(dense[:, first] - dense[:, second], axis=-1).min()
            assert closest[first, second] <= sampled + 1e-9  # never above what is seen
            assert closest[first, second] >= sampled - 20.0 * trajectory.duration / 20000  # sampling's own error
    assert np.all(np.isinf(closest[np.tril_indices(robots)]))


# ---- the NLP ----


def test_unconstrained_robots_take_exactly_their_path_time() -> None:
    # Far apart, no tree: the minimum time is the longest path at max speed.
    paths = [np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), np.array([[100.0, 0.0], [100.0, 5.0]])]
    trajectory = solve_joint(paths, np.empty((0, 2), dtype=np.int64), **LIMITS, intervals=4)
    assert isinstance(trajectory, Trajectory)
    assert trajectory.duration == pytest.approx(20.0, rel=1e-5)
    assert path_deviation(trajectory, paths) < 1e-6
    np.testing.assert_allclose(trajectory.positions[-1], [[10.0, 10.0], [100.0, 5.0]])


def test_a_link_makes_the_leader_wait_for_its_follower() -> None:
    # The leader's path is short, the follower's detours: racing ahead, or even the
    # synchronous schedule, would break the link; waiting costs nothing.
    paths = [np.array([[0.0, 0.0], [20.0, 0.0]]), np.array([[-25.0, 0.0], [-25.0, 20.0], [0.0, 20.0]])]
    edges = np.array([[0, 1]])
    assert not check(synchronous_trajectory(paths, MAX_SPEED), edges).ok
    trajectory = solve_joint(paths, edges, **LIMITS, intervals=6)
    assert isinstance(trajectory, Trajectory)
    assert check(trajectory, edges).ok
    assert trajectory.duration == pytest.approx(path_length(paths[1]) / MAX_SPEED, rel=1e-5)
    assert path_deviation(trajectory, paths) < 1e-6


def test_crossing_robots_get_a_separation_slot_and_pass_apart() -> None:
    # Both reach the crossing at t = 10 when each drives at full speed.
    paths = [np.array([[-10.0, 0.0], [10.0, 0.0]]), np.array([[0.0, -10.0], [0.0, 10.0]])]
    edges = np.array([[0, 1]])
    result = solve_joint_state(paths, edges, **LIMITS, intervals=4)
    assert not isinstance(result, SolveFailure)
    trajectory, state = result
    assert state.pairs == ((0, 1),)
    assert pair_closest_approach(trajectory)[0, 1] >= SEPARATION - 1e-6
    assert check(trajectory, edges).ok
    assert trajectory.duration > 20.0  # one of them had to give way


def test_a_warm_start_gives_the_cold_answer() -> None:
    move = random_move(6, 2, np.random.default_rng(7))
    cold = solve_joint_state(move.paths, move.tree_edges, **LIMITS, intervals=4)
    assert not isinstance(cold, SolveFailure)
    warm = solve_joint_state(move.paths, move.tree_edges, **LIMITS, intervals=4, warm_start=cold[1])
    assert not isinstance(warm, SolveFailure)
    assert warm[0].duration == pytest.approx(cold[0].duration, rel=1e-5)
    # A state from another corner assignment is not used (a different knot grid).
    other = SolverState(cold[1].shape, cold[1].x, cold[1].lam_x, cold[1].lam_g, pairs=cold[1].pairs, assignment="arc")
    again = solve_joint_state(move.paths, move.tree_edges, **LIMITS, intervals=4, warm_start=other)
    assert not isinstance(again, SolveFailure)
    assert again[0].duration == pytest.approx(cold[0].duration, rel=1e-5)


def test_a_transit_no_timing_can_keep_fails_with_the_stage_named() -> None:
    # Robot 1 must go out to 80 and back while its parent cannot move: no timing helps.
    # (Starts and targets are data to the NLP; plan_motion checks them before.)
    paths = [np.array([[0.0, 0.0]]), np.array([[0.0, 5.0], [0.0, 80.0], [0.0, 5.0]])]
    failure = solve_joint(paths, np.array([[0, 1]]), **LIMITS, intervals=4)
    assert isinstance(failure, SolveFailure) and failure.stage == "joint"


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(2, 8), segments=st.integers(1, 3))
def test_random_moves_keep_links_separation_speed_and_paths(seed: int, robots: int, segments: int) -> None:
    move = random_move(robots, segments, np.random.default_rng(seed))
    trajectory = solve_joint(move.paths, move.tree_edges, **LIMITS, intervals=2 * segments)
    assert isinstance(trajectory, Trajectory)  # a connected timing exists by construction
    assert check(trajectory, move.tree_edges).ok
    assert path_deviation(trajectory, move.paths) < 1e-6
    np.testing.assert_allclose(trajectory.positions[0], move.starts)
    np.testing.assert_allclose(trajectory.positions[-1], move.targets)
    assert trajectory.duration >= max(map(path_length, move.paths)) / MAX_SPEED - 1e-6
