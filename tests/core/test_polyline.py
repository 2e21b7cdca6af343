"""Polyline arithmetic (``core/polyline.py``): the one arc-length function every layer uses."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.polyline import arc_lengths, path_length, point_along
from planner.column import points_at
from planner.dash import sample_arcs
from trajopt.paths import knot_grid


def _path(seed: int, points: int) -> np.ndarray:
    path = np.random.default_rng(seed).uniform(0, 40, size=(points, 2))
    if points > 2:
        path[1] = path[2]  # a zero-length segment
    return path


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7))
def test_arc_lengths_start_at_zero_grow_and_end_at_the_length(seed: int, points: int) -> None:
    path = _path(seed, points)
    arcs = arc_lengths(path)
    assert arcs.shape == (points,) and arcs[0] == 0.0
    assert np.all(np.diff(arcs) >= 0.0)
    assert np.isclose(arcs[-1], path_length(path), rtol=1e-12, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 7), st.floats(0.0, 1.2))
def test_the_point_at_an_arc_is_where_every_layer_puts_it(seed: int, points: int, fraction: float) -> None:
    """``point_along``, the column's ``points_at`` and the dash's samples agree on the point an arc length
    along a path, and the head ``point_along`` cuts is that long."""
    path = _path(seed, points)
    total = path_length(path)
    arc = fraction * total
    point, head = point_along(path, arc)
    np.testing.assert_allclose(point, points_at(path, np.array([arc]))[0], atol=1e-9)
    assert np.isclose(path_length(head), min(arc, total), atol=1e-9)
    arcs, samples = sample_arcs(path, max(total / 5, 1e-3), np.inf)
    np.testing.assert_array_equal(samples, points_at(path, arcs))  # the same float operations


def test_the_knot_grid_uses_the_same_arc_lengths() -> None:
    """trajopt's knot grid bounds each robot's progress by the arc lengths of its clean path."""
    path = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])
    grid = knot_grid([path], 4)
    assert grid.lower[0, 0] == 0.0 and grid.upper[0, -1] == arc_lengths(path)[-1] == 11.0
