"""The independent checker and the trajectory value type."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

import trajopt.types
from trajopt import Trajectory, check_trajectory, connected_prefix


def crossing_pair() -> Trajectory:
    # robot 1 passes robot 0 at distance 1 at t = 5, and ends 10 away
    return Trajectory(
        np.array([0.0, 10.0]),
        np.array([[[0.0, 0.0], [-5.0, 1.0]], [[0.0, 0.0], [5.0, 1.0]]]),
    )


def test_check_reports_worst_edge_and_closest_approach() -> None:
    verdict = check_trajectory(crossing_pair(), np.array([[0, 1]]), transit_range=10.0, min_separation=0.5, step=0.01)
    assert verdict.ok
    assert verdict.max_edge == pytest.approx(np.hypot(5.0, 1.0))
    assert verdict.closest_distance == pytest.approx(1.0)
    assert verdict.closest_time == pytest.approx(5.0)
    assert verdict.max_speed == pytest.approx(1.0)


def test_check_fails_on_separation_link_and_speed() -> None:
    edges = np.array([[0, 1]])
    assert not check_trajectory(crossing_pair(), edges, transit_range=10.0, min_separation=1.5).ok
    assert not check_trajectory(crossing_pair(), edges, transit_range=5.0, min_separation=0.5).ok
    assert not check_trajectory(crossing_pair(), edges, transit_range=10.0, min_separation=0.5, max_speed=0.9).ok


def test_trajectory_clamps_and_stops() -> None:
    trajectory = crossing_pair()
    assert np.allclose(trajectory.position(-1.0), trajectory.positions[0])
    assert np.allclose(trajectory.position(99.0), trajectory.positions[-1])
    assert np.allclose(trajectory.velocity(3.0), [[0.0, 0.0], [1.0, 0.0]])
    assert np.allclose(trajectory.velocity(10.0), 0.0)


def test_connected_prefix_cuts_exactly_at_the_first_break() -> None:
    paths = [np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[3.0, 0.0], [30.0, 0.0]])]
    prefix = connected_prefix(paths, np.array([[0, 1]]), transit_range=12.0, max_speed=1.0, min_separation=1.0)
    assert prefix.duration == pytest.approx(9.0, abs=1e-6)
    assert np.allclose(prefix.positions[-1, 1], [12.0, 0.0], atol=1e-6)


def test_doctests() -> None:
    assert doctest.testmod(trajopt.types).failed == 0


def test_the_checker_asks_the_comm_model_about_every_tree_link():
    """Within the distance bound, a tree link the model drops is reported; one that starts
    broken is left to the bound; with the bound below R_c the disc changes nothing."""
    from core.comm import DiscModel

    times = np.array([0.0, 1.0])
    stretch = Trajectory(times, np.array([[[0.0, 0.0], [10.0, 0.0]], [[0.0, 0.0], [30.0, 0.0]]]))
    plain = check_trajectory(stretch, np.array([[0, 1]]), transit_range=40.0, min_separation=1.0)
    asked = check_trajectory(stretch, np.array([[0, 1]]), transit_range=40.0, min_separation=1.0,
                             model=DiscModel(25.0))  # fmt: skip
    assert plain.ok and plain.broken_link is None
    assert not asked.ok and asked.broken_link == (0, 1)
    shrink = Trajectory(times, stretch.positions[::-1].copy())
    assert check_trajectory(shrink, np.array([[0, 1]]), transit_range=40.0, min_separation=1.0,
                            model=DiscModel(25.0)).ok  # fmt: skip
    below = check_trajectory(stretch, np.array([[0, 1]]), transit_range=30.0, min_separation=1.0,
                             model=DiscModel(35.0))  # fmt: skip
    assert below.ok and below.broken_link is None
