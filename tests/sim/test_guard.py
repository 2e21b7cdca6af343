"""The execution guard's obstacle test (sim/guard.py) against its plain form."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.grid import cells_of, disc_offsets
from planner.belief import FREE, OCCUPIED, BeliefMap
from sim.guard import blocked_robot


def plain_blocked_robot(ahead: np.ndarray, footprint: np.ndarray, belief: BeliefMap) -> int | None:
    """Every grown point of every robot looked up (the guard before its per-robot box test)."""
    if len(ahead) == 0:
        return None
    points = ahead[:, :, None, :] + footprint[None, None, :, :]
    rows, cols = cells_of(points, belief.cells.shape)
    hit = (belief.cells[rows, cols] == OCCUPIED).any(axis=(0, 2))
    return int(np.argmax(hit)) if hit.any() else None


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 12), st.integers(1, 14), st.sampled_from([0.0, 0.002, 0.02, 0.2]))
def test_the_box_test_finds_the_robot_every_point_finds(seed: int, steps: int, robots: int, density: float) -> None:
    rng = np.random.default_rng(seed)
    size = 40
    cells = np.where(rng.random((size, size)) < density, OCCUPIED, FREE).astype(np.uint8)
    belief = BeliefMap(cells)
    # robots anywhere, some off the map (the cells clip), moving up to half a unit per step
    starts = rng.uniform(-3.0, size + 3.0, size=(robots, 2))
    ahead = starts + np.cumsum(rng.uniform(-0.5, 0.5, size=(steps, robots, 2)), axis=0)
    footprint = disc_offsets(float(rng.choice([0.5, 1.5, 2.5])))
    assert blocked_robot(ahead, footprint, belief) == plain_blocked_robot(ahead, footprint, belief)


def test_the_guard_names_the_first_blocked_robot() -> None:
    cells = np.full((30, 30), FREE, dtype=np.uint8)
    cells[10, 20] = cells[25, 5] = OCCUPIED
    ahead = np.array([[[2.5, 2.5], [19.0, 10.5], [5.5, 24.0]]])  # robot 0 is clear; 1 and 2 touch a cell
    assert blocked_robot(ahead, disc_offsets(1.5), BeliefMap(cells)) == 1
    assert blocked_robot(ahead[:, :1], disc_offsets(1.5), BeliefMap(cells)) is None
