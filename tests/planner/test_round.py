"""Small helpers of the pack planner's round."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.paths import point_along
from planner.round import PATH_SAMPLE_STEP, samples_near_end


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
