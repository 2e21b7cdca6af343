"""Coverage counts only free cells reachable from the start."""

import numpy as np
import pytest

from planner.belief import FREE, BeliefMap
from sim.coverage import Coverage, reachable_mask, unreachable_regions
from sim.world import World

RING = [[(40, 40), (80, 40), (80, 80), (40, 80)], [(50, 50), (70, 50), (70, 70), (50, 70)]]


def _ring_world() -> World:
    # A closed square ring: the 20x20 room inside it cannot be reached from outside.
    outer, inner = RING
    from shapely.geometry import Polygon

    return World(100, 100, (Polygon(outer, [inner]),))


def test_pocket_is_excluded_from_the_denominator():
    world = _ring_world()
    starts = np.array([[10.0, 10.0]])
    coverage = Coverage(world, starts)
    free = int((~world.occupied_mask).sum())
    assert coverage.total == free - 20 * 20
    assert not reachable_mask(world, starts)[60, 60]


def test_unreachable_pocket_is_reported():
    regions = unreachable_regions(_ring_world(), np.array([[10.0, 10.0]]))
    assert len(regions) == 1
    assert regions[0].cells == 400
    assert regions[0].bounds == (50, 50, 70, 70)
    assert "400 cells" in str(regions[0])


def test_seeing_the_pocket_adds_nothing():
    world = _ring_world()
    coverage = Coverage(world, np.array([[10.0, 10.0]]))
    belief = BeliefMap.empty(100, 100)
    belief.cells[50:70, 50:70] = FREE
    assert coverage.of(belief) == 0.0
    belief.cells[:] = FREE
    assert coverage.of(belief) == pytest.approx(1.0)
