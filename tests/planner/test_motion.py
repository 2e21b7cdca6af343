"""The batched synchronous-motion test gives the one-path test's answers, bit for bit
(planner/motion.py: ``synchronous_samples_of`` and ``admissible_motions`` against
``synchronous_samples`` and ``motion_admissible``)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.comm import COMM_MODELS, make_comm_model
from planner.motion import (
    TAU_SAMPLES,
    admissible_motions,
    motion_admissible,
    synchronous_samples,
    synchronous_samples_of,
)


def random_paths(rng: np.random.Generator, count: int, scale: float) -> list[np.ndarray]:
    """Polylines of 1 to 7 points, some with repeated vertices, some all one point."""
    paths = []
    for _ in range(count):
        size = int(rng.integers(1, 8))
        path = rng.uniform(-scale, scale, size=(size, 2)) + rng.uniform(0, 500, size=2)
        kind = rng.integers(0, 4)
        if kind == 0 and size > 2:
            path[int(rng.integers(1, size))] = path[int(rng.integers(0, size - 1))]  # a zero-length segment
        elif kind == 1:
            path[:] = path[0]  # a robot that stays, written as several points
        elif kind == 2 and size > 1:
            path = np.round(path)  # lattice points: samples land on vertices exactly
        paths.append(path)
    return paths


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.sampled_from([1e-6, 1.0, 40.0, 300.0]))
def test_batched_samples_are_the_one_path_samples_bit_for_bit(seed: int, count: int, scale: float) -> None:
    paths = random_paths(np.random.default_rng(seed), count, scale)
    batch = synchronous_samples_of(paths)
    assert batch.shape == (count, TAU_SAMPLES, 2)
    for path, samples in zip(paths, batch, strict=True):
        assert synchronous_samples(path).tobytes() == samples.tobytes()


def test_batched_samples_of_no_paths_and_of_one_point_paths() -> None:
    assert synchronous_samples_of([]).shape == (0, TAU_SAMPLES, 2)
    points = [np.array([[3.0, 4.0]]), np.array([3.0, 5.0])]
    assert np.array_equal(synchronous_samples_of(points), np.stack([synchronous_samples(p) for p in points]))


@pytest.mark.parametrize("model_name", [None, *sorted(COMM_MODELS)])
@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    count=st.integers(1, 10),
    placed=st.integers(0, 6),
    transit_range=st.floats(5.0, 40.0),
    min_separation=st.floats(0.0, 12.0),
    comm_range=st.floats(10.0, 45.0),
)
def test_batched_admission_is_the_one_motion_admission(
    model_name: str | None,
    seed: int,
    count: int,
    placed: int,
    transit_range: float,
    min_separation: float,
    comm_range: float,
) -> None:
    """Candidates around a moving parent, near the range and spacing bounds, so both answers occur."""
    rng = np.random.default_rng(seed)
    parent_path = rng.uniform(200, 240, size=(int(rng.integers(1, 4)), 2))
    parent = synchronous_samples(parent_path)
    others = [parent, *(synchronous_samples(p) for p in random_paths(rng, placed, 20.0))]
    others = [o - o[0] + parent[0] + rng.uniform(-25, 25, size=2) for o in others]  # near the parent
    paths = [p - p[0] + parent[0] + rng.uniform(-30, 30, size=2) for p in random_paths(rng, count, 25.0)]
    motions = synchronous_samples_of(paths)
    model = None if model_name is None else make_comm_model(model_name, comm_range)
    for root in (False, True):
        anchor = None if root else parent
        expected = [motion_admissible(m, anchor, others, transit_range, min_separation, model) for m in motions]
        assert admissible_motions(motions, anchor, others, transit_range, min_separation, model).tolist() == expected
        loose = [motion_admissible(m, anchor, [], transit_range, min_separation, model) for m in motions]
        assert admissible_motions(motions, anchor, [], transit_range, min_separation, model).tolist() == loose


def test_the_batch_admits_and_rejects() -> None:
    """Not vacuous: one motion keeps the link, one breaks it, one runs into a placed robot."""
    parent = np.zeros((TAU_SAMPLES, 2))
    keeps, breaks, collides = ([[10.0, 0.0], [20.0, 0.0]], [[10.0, 0.0], [50.0, 0.0]], [[0.0, 10.0], [0.0, -10.0]])
    motions = synchronous_samples_of([np.array(keeps), np.array(breaks), np.array(collides)])
    assert admissible_motions(motions, parent, [parent], 30.0, 2.0).tolist() == [True, False, False]
