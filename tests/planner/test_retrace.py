"""Walking a recorded move back retraces only what was driven, and the rewind's obstacle test is the guard's.

Issue #11 (dense 7308, office 718): a robot the guard halted part-way along a segment was walked
back via the segment's far vertex, on into the wall that halted it, so the walk back was refused,
the rewind cleared its record and the pack stayed tethered for good. ``convoy.retreat_move`` now
retraces from the robot's nearest segment; ``walkback.guard_clear`` is ``sim.guard``'s own test.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.comm import make_comm_model
from core.grid import FOOTPRINT_SLACK, disc_offsets
from core.polyline import path_length, point_along
from planner import walkback
from planner.belief import OCCUPIED, BeliefMap
from planner.convoy import retreat_move
from planner.walkback import SAMPLE, guard_clear
from sim import tracking
from sim.guard import blocked_robot


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 6), st.floats(0.05, 1.0))
def test_a_walk_back_is_never_longer_than_the_way_driven(seed, corners, driven):
    """A robot halted after ``driven`` of its path walks back at most that far, and to its start."""
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.uniform(-20, 20, size=(corners, 2)), axis=0) + 100
    length = path_length(path)
    arc = max(driven * length, 1.0)
    here = point_along(path, arc)[0]
    move = retreat_move(here[None], path[:1], [path], 30.0, make_comm_model("disc", 35.0), 0.0,
                        np.zeros((0, 2), dtype=np.int64))  # fmt: skip
    assert move is not None
    back = move.paths[0]
    assert np.allclose(back[0], here) and np.allclose(back[-1], path[0])
    assert path_length(back) <= arc + 1e-6


def test_a_robot_halted_short_of_a_corner_walks_straight_back():
    """The dense 7308 case: halted 8.9 short of the corner its path turned at, 19.9 from its start."""
    path = np.array([[181.4, 263.0], [206.5, 277.5], [220.0, 260.0]])
    here = np.array([198.7, 273.0])
    move = retreat_move(here[None], path[:1], [path], 30.0, make_comm_model("disc", 35.0), 0.0,
                        np.zeros((0, 2), dtype=np.int64))  # fmt: skip
    assert move is not None
    assert np.allclose(move.paths[0], [here, path[0]], atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.floats(0.5, 3.0))
def test_guard_clear_is_the_guards_own_test(seed, radius):
    """``guard_clear`` on a path is ``sim.guard.blocked_robot`` on the path's points ``SAMPLE`` apart."""
    assert walkback.FOOTPRINT_SLACK == tracking.FOOTPRINT_SLACK  # the slack the guard runs with
    rng = np.random.default_rng(seed)
    belief = BeliefMap.empty(60, 60)
    cells = rng.integers(0, 60, size=(rng.integers(1, 40), 2))
    belief.cells[cells[:, 0], cells[:, 1]] = OCCUPIED
    path = rng.uniform(5, 55, size=(rng.integers(2, 5), 2))
    points = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        count = max(int(np.ceil(np.linalg.norm(b - a) / SAMPLE)), 1)
        points.append(a + np.linspace(0.0, 1.0, count + 1)[1:, None] * (b - a))
    ahead = np.vstack(points)[:, None, :]  # (K, 1, 2)
    blocked = blocked_robot(ahead, disc_offsets(radius + FOOTPRINT_SLACK), belief) is not None
    assert guard_clear(belief, [path], radius) == (not blocked)
