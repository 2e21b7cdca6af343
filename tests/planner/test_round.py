"""Small helpers of the pack planner's round."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.polyline import point_along
from planner.belief import BeliefMap
from planner.gain import VisibilityGain
from planner.paths import RoadmapCache
from planner.round import PATH_SAMPLE_STEP, Round, samples_near_end


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7), st.floats(0.0, 60.0))
def test_samples_near_end_are_point_along_samples(seed: int, points: int, reach: float) -> None:
    """Bit for bit what one ``point_along`` call per arc gives, repeated vertices included."""
    rng = np.random.default_rng(seed)
    path = rng.uniform(0, 40, size=(points, 2))
    if points > 2:
        path[1] = path[2]  # a zero-length segment
    reversed_path = path[::-1]
    total = float(np.linalg.norm(np.diff(reversed_path, axis=0), axis=1).sum())
    arcs = np.arange(PATH_SAMPLE_STEP, min(total, reach) + 1e-9, PATH_SAMPLE_STEP)
    expected = np.array([point_along(reversed_path, arc)[0] for arc in arcs]).reshape(-1, 2)
    expected = expected[np.linalg.norm(expected - path[-1], axis=1) <= reach]
    assert np.array_equal(samples_near_end(path, reach), expected)


def test_union_gain_counts_what_the_robots_placed_so_far_do_not_see() -> None:
    belief = BeliefMap.empty(120, 120)
    gain = VisibilityGain(belief, 20.0)
    roadmap = RoadmapCache(3.0, 2.0, 1.0)(belief)
    positions = np.array([[40.0, 60.0], [80.0, 60.0]])
    round_ = Round(belief, positions, roadmap, gain, roadmap.distances_from(positions), union_gain=True)
    here, beside, apart = np.array([[40.5, 60.5]]), np.array([[50.5, 60.5]]), np.array([[90.5, 60.5]])
    assert round_.fresh_gain(beside)[0] == gain(beside)[0] and round_.placed_gain() == 0.0
    round_.assign(0, here[0], here)
    assert round_.placed_gain() == pytest.approx(gain(here)[0])
    # a disc 10 units away overlaps the first one; one 50 units away does not
    assert round_.fresh_gain(beside)[0] < 0.5 * gain(beside)[0]
    assert round_.fresh_gain(apart)[0] == gain(apart)[0]
    round_.reset()
    assert round_.fresh_gain(beside)[0] == gain(beside)[0]
