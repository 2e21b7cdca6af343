"""Coverage: how much of the reachable free space the pack has seen.

Definition (every report in this project uses it):

    coverage = |explored cells  AND  reachable free cells| / |reachable free cells|

* A cell is *free* when its centre lies outside every ground-truth obstacle (and, for a
  map file, no obstacle pixel touches it: ``World.cells``).
* It is *reachable* when it is 4-connected through free cells to the start area
  (the cells under the robots' start positions). Cells inside obstacles and
  pockets sealed off from the start do not count.
* It is *explored* when the belief map holds it as FREE or OCCUPIED.

Reachability is by cells, not by robot footprint: a gap narrower than a robot
still joins two regions, because the lidar sees through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from core.grid import cells_of
from core.types import Mask, Points2D
from planner.belief import BeliefMap
from sim.world import World

FOUR_CONNECTED = ndimage.generate_binary_structure(2, 1)


@dataclass(frozen=True)
class Region:
    """A pocket of free cells that the start area cannot reach.

    Attributes:
        cells: how many cells it holds.
        bounds: ``(x_min, y_min, x_max, y_max)`` of the pocket [map units].
    """

    cells: int
    bounds: tuple[int, int, int, int]

    def __str__(self) -> str:
        x0, y0, x1, y1 = self.bounds
        return f"{self.cells} cells in x {x0}..{x1}, y {y0}..{y1}"


def reachable_mask(world: World, starts: Points2D) -> Mask:
    """``(H, W)`` free cells 4-connected to any start cell."""
    free = ~world.occupied_mask
    labels, _count = ndimage.label(free, structure=FOUR_CONNECTED)
    rows, cols = cells_of(np.asarray(starts, float), free.shape)
    start_labels = np.unique(labels[rows, cols])
    start_labels = start_labels[start_labels > 0]
    return np.isin(labels, start_labels)


def unreachable_regions(world: World, starts: Points2D) -> list[Region]:
    """Free pockets the start area cannot reach, largest first."""
    pockets = ~world.occupied_mask & ~reachable_mask(world, starts)
    labels, count = ndimage.label(pockets, structure=FOUR_CONNECTED)
    regions = []
    for index, window in enumerate(ndimage.find_objects(labels), start=1):
        if window is None:
            continue
        size = int(np.count_nonzero(labels[window] == index))
        rows, cols = window
        regions.append(Region(size, (cols.start, rows.start, cols.stop, rows.stop)))
    return sorted(regions, key=lambda region: -region.cells)


class Coverage:
    """Measures coverage of a belief map against one world and start area."""

    def __init__(self, world: World, starts: Points2D) -> None:
        self.reachable = reachable_mask(world, starts)
        self.total = int(np.count_nonzero(self.reachable))

    def of(self, belief: BeliefMap) -> float:
        """Fraction of the reachable free cells that ``belief`` has explored."""
        if self.total == 0:
            return 1.0
        return float(np.count_nonzero(belief.known & self.reachable)) / self.total


def footprint_share(occupied: Mask, reachable: Mask, starts: Points2D, keep_off: float, sensing_range: float) -> float:
    """The share of the ``reachable`` free cells within ``sensing_range`` of where a robot centre may stand.

    ``occupied``: the cells an obstacle touches (a lidar hit anywhere in a cell marks it). A
    robot centre may stand at a cell whose centre is further than ``keep_off`` from every
    occupied cell's centre and that is 4-connected to a start through such cells. The planner
    keeps its centres ``radius + clearance + simplify_tolerance`` from the edges of the cells it
    knows occupied (``planner.outline.inflated_obstacles``), which is ``keep_off`` = that + 0.5
    between centres. Occlusion is ignored, so the share is an upper bound on the coverage a
    pack of that footprint can reach: passages narrower than ``2 keep_off - 1`` cells are closed
    to it (a map file drawn at too small a ``[map] scale``).
    """
    if not occupied.any() or not reachable.any():
        return 1.0
    room = ndimage.distance_transform_edt(~occupied) > keep_off
    labels, _count = ndimage.label(room, structure=FOUR_CONNECTED)
    near = np.zeros(room.shape, dtype=bool)  # the starts' cells and a ring keep_off + 1 round them
    rows, cols = cells_of(np.asarray(starts, float), room.shape)
    near[rows, cols] = True
    near = ndimage.distance_transform_edt(~near) <= keep_off + 1
    start_labels = np.unique(labels[near & room])
    stand = np.isin(labels, start_labels[start_labels > 0])
    if not stand.any():
        return 0.0
    seen = ndimage.distance_transform_edt(~stand) <= sensing_range
    return float(np.count_nonzero(seen & reachable)) / float(np.count_nonzero(reachable))
