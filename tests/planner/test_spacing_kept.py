"""The exact pair spacing of two synchronous motions (``motion.closest_approach``, ``spacing_kept``),
always on in the DFS admission (issue #11, the seventh session's maze wedges)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.polyline import path_length
from planner.motion import closest_approach, longest_gap, near_misses, offsets, spacing_kept, synchronous_samples_of
from trajopt import connected_prefix

coordinate = st.floats(-30.0, 30.0, allow_nan=False)
point = st.tuples(coordinate, coordinate)
path = st.lists(point, min_size=1, max_size=4).map(lambda p: np.array(p, dtype=np.float64))


def _dense_gaps(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """The gaps of the two synchronous motions at 20 001 instants."""
    return np.linalg.norm(offsets(first, second, np.linspace(0.0, 1.0, 20001)), axis=1)


@settings(max_examples=200, deadline=None)
@given(path, path)
def test_closest_approach_is_exact(first: np.ndarray, second: np.ndarray) -> None:
    exact = closest_approach(first, second)
    dense = float(_dense_gaps(first, second).min())
    assert exact <= dense + 1e-9  # never above any instant's gap
    assert exact >= dense - 0.01 * (1.0 + path_length(first) + path_length(second))  # and a true minimum


def test_the_maze_dip_the_samples_miss() -> None:
    # Maze 400^2, map seed 6154, run seed 3227, iteration 81: r6 and r7 stand 4.986 apart and
    # their ~175-unit moves close in right after the start, between the first two samples.
    six = np.array([[339.5, 65.3], [339.0, 61.0], [169.6, 16.6]])
    seven = np.array([[337.2, 60.9], [169.6, 5.5]])
    start = float(np.linalg.norm(six[0] - seven[0]))
    samples = synchronous_samples_of([six, seven])
    sampled = float(np.linalg.norm(samples[0] - samples[1], axis=1).min())
    assert sampled >= min(5.0, start) - 1e-9  # the samples see no dip
    assert not spacing_kept(six, seven, 5.0)
    # and the trajectory stage carries out next to nothing of it
    prefix = connected_prefix([six, seven], np.zeros((0, 2), dtype=np.int64), transit_range=1e9, max_speed=1.0,
                              min_separation=min(5.0, start) - 1e-6)  # fmt: skip
    assert prefix.duration < 1e-3


@settings(max_examples=200, deadline=None)
@given(st.lists(path, min_size=1, max_size=3), st.lists(path, min_size=1, max_size=3))
def test_near_misses_covers_every_dip(motions: list[np.ndarray], others: list[np.ndarray]) -> None:
    # a pair near_misses leaves out keeps the spacing exactly: the filter loses no dip
    near = near_misses(synchronous_samples_of(motions), synchronous_samples_of(others),
                       np.array([path_length(p) for p in motions]), np.array([path_length(p) for p in others]),
                       5.0)  # fmt: skip
    for i, first in enumerate(motions):
        for j, second in enumerate(others):
            if not near[i, j]:
                assert spacing_kept(first, second, 5.0)


@settings(max_examples=200, deadline=None)
@given(path, path)
def test_longest_gap_is_exact(first: np.ndarray, second: np.ndarray) -> None:
    """``longest_gap`` is the greatest gap at any instant (the walk back's exact link test, issue #11)."""
    dense = float(_dense_gaps(first, second).max())
    exact = longest_gap(first, second)
    assert exact >= dense - 1e-9  # never below any instant's gap
    assert exact <= dense + 0.01 * (1.0 + path_length(first) + path_length(second))  # and a true maximum
