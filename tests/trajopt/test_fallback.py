"""trajopt/fallback.py: the halt and the exact connected prefix of the synchronous schedule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trajopt import check_trajectory, connected_prefix, halt, synchronous_trajectory
from trajopt.random_problems import embed_tree, random_tree

TRANSIT_RANGE, MAX_SPEED, SEPARATION = 12.0, 1.0, 2.0
LIMITS = dict(transit_range=TRANSIT_RANGE, max_speed=MAX_SPEED, min_separation=SEPARATION)
ONE_EDGE = np.array([[0, 1]])


def test_halt_stays_at_the_starts() -> None:
    starts = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    trajectory = halt(starts)
    assert trajectory.duration == 0.0 and trajectory.robots == 3
    np.testing.assert_array_equal(trajectory.position(5.0), starts)
    np.testing.assert_array_equal(trajectory.velocity(0.0), 0.0)
    starts[0] = 99.0
    assert trajectory.positions[0, 0, 0] == 1.0  # a copy, not a view of the caller's array


def test_a_schedule_that_keeps_everything_is_returned_whole() -> None:
    paths = [np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[5.0, 0.0], [5.0, 5.0], [15.0, 5.0]])]
    prefix = connected_prefix(paths, ONE_EDGE, **LIMITS)
    schedule = synchronous_trajectory(paths, MAX_SPEED)
    np.testing.assert_array_equal(prefix.times, schedule.times)
    np.testing.assert_array_equal(prefix.positions, schedule.positions)


def test_robots_closing_in_stop_at_the_separation() -> None:
    # Head on: the gap shrinks from 20 to 0.5 at 1.95 per second; it reaches 2 at t = 18 / 1.95.
    paths = [np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[20.0, 0.0], [10.5, 0.0]])]
    prefix = connected_prefix(paths, ONE_EDGE, transit_range=30.0, max_speed=MAX_SPEED, min_separation=SEPARATION)
    assert prefix.duration == pytest.approx(18.0 / 1.95, abs=1e-6)
    gap = np.linalg.norm(prefix.positions[-1, 0] - prefix.positions[-1, 1])
    assert SEPARATION <= gap <= SEPARATION + 1e-6


def test_a_first_motion_that_breaks_the_link_gives_a_standstill() -> None:
    paths = [np.array([[0.0, 0.0], [-5.0, 0.0]]), np.array([[TRANSIT_RANGE, 0.0], [TRANSIT_RANGE + 5.0, 0.0]])]
    prefix = connected_prefix(paths, ONE_EDGE, **LIMITS)
    assert prefix.duration == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(prefix.positions[-1], [[0.0, 0.0], [TRANSIT_RANGE, 0.0]], atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(2, 6), corners=st.integers(0, 2))
def test_the_prefix_keeps_everything_and_is_the_longest_that_does(seed: int, robots: int, corners: int) -> None:
    rng = np.random.default_rng(seed)
    edges = random_tree(robots, rng)
    starts = embed_tree(edges, np.zeros(2), TRANSIT_RANGE, SEPARATION, rng)
    # Paths with random corners and targets: most schedules break a link or a separation.
    paths = [
        np.vstack([start, start + np.cumsum(rng.uniform(-8.0, 8.0, (corners + 1, 2)), axis=0)]) for start in starts
    ]
    schedule = synchronous_trajectory(paths, MAX_SPEED)
    prefix = connected_prefix(paths, edges, **LIMITS)
    verdict = check_trajectory(prefix, edges, **LIMITS, step=prefix.duration / 2000 + 1e-9)
    assert verdict.ok
    # A prefix: the same motion as the schedule up to where it stops.
    probe = np.linspace(0.0, prefix.duration, 50)
    np.testing.assert_allclose(prefix.positions_at(probe), schedule.positions_at(probe), atol=1e-9)
    if prefix.duration < schedule.duration - 1e-9:
        # ...and the longest: just past the cut, the schedule breaks something.
        later = schedule.position(min(prefix.duration + 1e-4, schedule.duration))
        links = np.linalg.norm(later[edges[:, 0]] - later[edges[:, 1]], axis=1)
        gaps = np.linalg.norm(later[:, None] - later[None], axis=2)[np.triu_indices(robots, k=1)]
        assert links.max() > TRANSIT_RANGE or gaps.min() < SEPARATION


def test_the_prefix_stops_before_the_comm_model_drops_a_link_it_started_with():
    """Within a distance bound the model does not honour (as no run uses), the prefix is cut
    at the last sample the model still links; with the disc below R_c nothing changes."""
    from core.comm import DiscModel

    paths = [np.array([[0.0, 0.0]]), np.array([[10.0, 0.0], [30.0, 0.0]])]
    edges = np.array([[0, 1]])
    plain = connected_prefix(paths, edges, transit_range=40.0, max_speed=1.0, min_separation=1.0)
    cut = connected_prefix(paths, edges, transit_range=40.0, max_speed=1.0, min_separation=1.0, model=DiscModel(25.0))
    assert plain.duration == pytest.approx(20.0)
    assert 14.9 < cut.duration <= 15.0 and cut.position(cut.duration)[1, 0] <= 25.0
    samples = cut.positions_at(np.linspace(0.0, cut.duration, 200))
    assert np.all(DiscModel(25.0).linked(samples[:, 0], samples[:, 1]))
    same = connected_prefix(paths, edges, transit_range=40.0, max_speed=1.0, min_separation=1.0, model=DiscModel(41.0))
    np.testing.assert_array_equal(same.times, plain.times)
    np.testing.assert_array_equal(same.positions, plain.positions)
