"""Belief updates from scans, and the frontier definition (4-neighbourhood)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from core.grid import cells_of
from core.types import Scan
from planner.belief import FREE, OCCUPIED, UNKNOWN, BeliefMap


def _scan(origin, end, hit):
    return Scan(np.array([origin], float), np.array([end], float), np.array([hit]))


def test_cells_along_a_ray_become_free_and_the_hit_cell_occupied():
    belief = BeliefMap.empty(20, 5)
    belief.apply_scan(_scan((0.5, 2.5), (10.0, 2.5), True))
    assert (belief.cells[2, 0:10] == FREE).all()
    assert belief.cells[2, 10] == OCCUPIED
    assert (belief.cells[2, 11:] == UNKNOWN).all()
    assert (belief.cells[[0, 1, 3, 4], :] == UNKNOWN).all()


def test_a_hit_on_the_far_face_of_a_cell_marks_the_cell_behind_the_face():
    belief = BeliefMap.empty(20, 5)
    # Coming from the right, the ray stops on the face x = 10 of an obstacle in [.., 10).
    belief.apply_scan(_scan((15.5, 2.5), (10.0, 2.5), True))
    assert belief.cells[2, 9] == OCCUPIED
    assert (belief.cells[2, 10:16] == FREE).all()


def test_a_miss_marks_its_whole_length_free_and_nothing_occupied():
    belief = BeliefMap.empty(20, 5)
    assert belief.apply_scan(_scan((0.5, 0.5), (0.5, 4.5), False)) == 5
    assert (belief.cells[:, 0] == FREE).all()
    assert not (belief.cells == OCCUPIED).any()


def test_occupied_is_sticky():
    belief = BeliefMap.empty(10, 3)
    belief.apply_scan(_scan((0.5, 1.5), (5.0, 1.5), True))
    belief.apply_scan(_scan((0.5, 1.5), (9.5, 1.5), False))
    assert belief.cells[1, 5] == OCCUPIED


def test_hits_on_the_boundary_wall_mark_nothing_outside():
    belief = BeliefMap.empty(10, 3)
    belief.apply_scan(_scan((5.5, 1.5), (10.0, 1.5), True))
    assert (belief.cells[1, 5:10] == FREE).all()


def test_frontier_is_free_with_an_unknown_4_neighbour():
    belief = BeliefMap.empty(5, 5)
    belief.cells[:] = FREE
    belief.cells[0, 0] = UNKNOWN
    belief.cells[4, 4] = OCCUPIED
    frontier = belief.frontier_mask()
    assert frontier[0, 1] and frontier[1, 0]
    assert not frontier[1, 1]  # touches the unknown cell only diagonally
    assert frontier.sum() == 2


def test_occupied_next_to_unknown_is_not_frontier():
    belief = BeliefMap.empty(3, 1)
    belief.cells[0] = [UNKNOWN, OCCUPIED, FREE]
    assert not belief.frontier_mask().any()


@given(st.floats(0, 99.999), st.floats(0, 49.999))
def test_point_cell_round_trip(x, y):
    rows, cols = cells_of(np.array([[x, y]]), (50, 100))
    assert cols[0] <= x < cols[0] + 1 and rows[0] <= y < rows[0] + 1
    centre = np.array([[cols[0] + 0.5, rows[0] + 0.5]])
    assert cells_of(centre, (50, 100)) == (rows, cols)
