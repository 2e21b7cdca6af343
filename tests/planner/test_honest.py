"""``planner/honest.py``: "no reachable frontier" only when the footprint reaches none.

A room whose only way out is a diagonal gap between two wall ends, wide enough for the round
footprint but closed by the roadmap's mitred corners: the frontier beyond it is unreachable on the
mitred roadmap, reachable on the bevelled one, and the planner (``verify_unreachable``) plans there
instead of ending the run.
"""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from planner.belief import FREE, OCCUPIED, UNKNOWN, BeliefMap
from planner.config import PlannerConfig
from planner.honest import bevel_reaches
from planner.interface import NO_REACHABLE_FRONTIER
from planner.outline import BEVEL, inflated_obstacles
from planner.pack import PackPlanner
from planner.paths import RoadmapCache
from planner.spec import PackSpec
from tests.planner.test_liveness import COMM, RADIUS, SENSING

SIZE = 64
ROBOTS = np.array([[48.5, 12.5], [54.5, 12.5]])


def _gap_world() -> BeliefMap:
    """Wall 1 rises to y = 30 at x 30-32; wall 2 runs right from x = 39 at y 37-39: their ends face each
    other diagonally 9.9 apart. The robots' room (right of wall 1, below wall 2) is known; beyond the gap
    the map is known up to the band x + y < 80, so its frontier lies past the gap only."""
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    room = (cols >= 32) & (rows < 37)
    cells = np.where(room | (rows + cols < 80), FREE, UNKNOWN).astype(np.uint8)
    cells[0:30, 30:32] = OCCUPIED
    cells[37:39, 39:SIZE] = OCCUPIED
    return BeliefMap(cells)


def _planner(verify: bool) -> PackPlanner:
    return PackPlanner(PlannerConfig(verify_unreachable=verify), PackSpec(COMM, SENSING, RADIUS))


def test_the_gap_is_open_to_the_round_footprint():
    """The premise: the robots' free component, eroded by the inflation (round), reaches the frontier."""
    belief = _gap_world()
    planner = _planner(True)
    inflation = planner.placement.ranges.inflation + 1.0  # the grid's one-cell growth as well
    room = ndimage.distance_transform_edt(belief.cells != OCCUPIED) > inflation
    labels, _ = ndimage.label(room)
    start = labels[int(ROBOTS[0, 1]), int(ROBOTS[0, 0])]
    assert start and (belief.frontier_mask() & (labels == start)).any()


def test_a_false_no_reachable_frontier_is_verified_and_the_pack_goes_there():
    belief = _gap_world()
    mitred = _planner(False)
    assert mitred.plan(belief, ROBOTS).termination == NO_REACHABLE_FRONTIER  # the mitres close the gap
    cache: RoadmapCache = mitred._roadmaps
    assert bevel_reaches(cache, belief, ROBOTS, SENSING, mitred.config.min_frontier_cells)
    honest = _planner(True)
    plan = honest.plan(belief, ROBOTS)
    assert plan.termination is None and honest.goal.point is not None
    assert honest._roadmaps.mitre_limit == BEVEL  # the rest of the run plans on the bevel
    assert not np.allclose(plan.targets, ROBOTS)


def test_a_true_no_reachable_frontier_stands():
    """Wall 2 moved down to close the gap for the round footprint too: the claim stands."""
    belief = _gap_world()
    belief.cells[37:39, 39:SIZE] = FREE
    belief.cells[31:33, 33:SIZE] = OCCUPIED
    planner = _planner(True)
    assert planner.plan(belief, ROBOTS).termination == NO_REACHABLE_FRONTIER


@settings(max_examples=40, deadline=None)
@given(arrays(np.bool_, (12, 12), elements=st.booleans()), st.floats(0.5, 4.0), st.sampled_from([0.0, 1.0]))
def test_the_bevel_keeps_the_inflation(mask, inflation, tolerance):
    """Safety: the bevelled outline covers every point within ``inflation`` of an occupied cell."""
    if not mask.any():
        return
    outline = inflated_obstacles(mask, inflation, tolerance, mitre_limit=BEVEL)
    rows, cols = np.nonzero(mask)
    cells = shapely.union_all(shapely.box(cols, rows, cols + 1.0, rows + 1.0))
    # the grid's one-cell growth stops at the map's edge
    must = shapely.buffer(cells, inflation * 0.999, quad_segs=16) & shapely.box(0, 0, 12, 12)
    assert shapely.buffer(outline, 1e-6).covers(must)
