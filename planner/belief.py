"""The belief map: what the pack knows about the world, cell by cell.

Cell states are ``UNKNOWN`` (never seen), ``FREE`` (seen, no obstacle) and
``OCCUPIED`` (a lidar ray stopped there). ``OCCUPIED`` is sticky: a later ray that
grazes the cell does not clear it, because the world is static and the cells a ray
stops in straddle an obstacle's outline.

Frontier cells are FREE cells with an UNKNOWN cell among their 4 neighbours
(up, down, left, right). The 4-neighbourhood is used so that a free cell that only
touches unknown space diagonally, through the corner of an obstacle, is not a
frontier.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from planner.types import Grid, Mask, Points2D, Scan

UNKNOWN = np.uint8(0)
FREE = np.uint8(1)
OCCUPIED = np.uint8(2)

RAY_SAMPLE_STEP = 0.5
"""Spacing of the samples taken along a ray when it is rasterised [cells].
Half a cell, so a ray that crosses a cell for at least half a cell marks it."""

HIT_NUDGE = 1e-3
"""How far past the hit point the hit cell is looked up [cells]. A ray that hits the
face ``x = 20`` of an obstacle spanning ``[10, 20)`` ends exactly on the cell
boundary; nudging along the ray puts the lookup inside the obstacle's cell."""


def cells_of(points: Points2D, shape: tuple[int, int]) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Row and column indices of the cells holding ``points``, clipped to the grid.

    >>> rows, cols = cells_of(np.array([[0.5, 2.9], [9.99, 0.0]]), (4, 10))
    >>> rows.tolist(), cols.tolist()
    ([2, 0], [0, 9])
    """
    height, width = shape
    cols = np.clip(np.floor(points[..., 0]).astype(np.intp), 0, width - 1)
    rows = np.clip(np.floor(points[..., 1]).astype(np.intp), 0, height - 1)
    return rows, cols


@dataclass
class BeliefMap:
    """An ``(H, W)`` occupancy grid of UNKNOWN / FREE / OCCUPIED cells.

    Attributes:
        cells: ``(H, W)`` uint8 grid, row = y, column = x.
    """

    cells: Grid = field(repr=False)

    @classmethod
    def empty(cls, width: int, height: int) -> BeliefMap:
        """An all-UNKNOWN map of ``width`` x ``height`` cells."""
        return cls(np.full((height, width), UNKNOWN, dtype=np.uint8))

    @property
    def width(self) -> int:
        """Map width W [cells]."""
        return int(self.cells.shape[1])

    @property
    def height(self) -> int:
        """Map height H [cells]."""
        return int(self.cells.shape[0])

    @property
    def known(self) -> Mask:
        """``(H, W)`` True where the cell has been seen (FREE or OCCUPIED)."""
        return self.cells != UNKNOWN

    def copy(self) -> BeliefMap:
        """An independent copy."""
        return BeliefMap(self.cells.copy())

    def apply_scan(self, scan: Scan) -> int:
        """Mark what ``scan`` saw: cells along each ray FREE, each hit cell OCCUPIED.

        Vectorised over all rays and samples at once.

        Returns:
            How many cells went from UNKNOWN to known.
        """
        before = int(np.count_nonzero(self.cells == UNKNOWN))
        shape = self.cells.shape
        delta = scan.endpoints - scan.origins
        lengths = np.linalg.norm(delta, axis=1)
        samples = int(np.ceil(lengths.max(initial=0.0) / RAY_SAMPLE_STEP)) + 1
        distance = np.arange(samples) * RAY_SAMPLE_STEP  # (S,) along the ray
        safe = np.where(lengths > 0, lengths, 1.0)
        fraction = distance[None, :] / safe[:, None]  # (R, S)
        # A ray that hit stops just short of the hit point; one that did not reaches its end.
        limit = np.where(scan.hits, 1.0 - 1e-9, 1.0)
        inside = fraction < limit[:, None]
        points = scan.origins[:, None, :] + fraction[..., None] * delta[:, None, :]
        rows, cols = cells_of(points[inside], shape)
        free_view = self.cells[rows, cols]
        self.cells[rows, cols] = np.where(free_view == OCCUPIED, OCCUPIED, FREE)
        misses = ~scan.hits
        rows_end, cols_end = cells_of(scan.endpoints[misses], shape)
        end_view = self.cells[rows_end, cols_end]
        self.cells[rows_end, cols_end] = np.where(end_view == OCCUPIED, OCCUPIED, FREE)
        if scan.hits.any():
            direction = delta[scan.hits] / safe[scan.hits, None]
            nudged = scan.endpoints[scan.hits] + HIT_NUDGE * direction
            # A hit on the map's boundary wall lands outside the grid: nothing to mark.
            on_map = (
                (nudged[:, 0] >= 0) & (nudged[:, 0] < shape[1]) & (nudged[:, 1] >= 0) & (nudged[:, 1] < shape[0])
            )
            hit_rows, hit_cols = cells_of(nudged[on_map], shape)
            self.cells[hit_rows, hit_cols] = OCCUPIED
        return before - int(np.count_nonzero(self.cells == UNKNOWN))

    def frontier_mask(self) -> Mask:
        """``(H, W)`` True on FREE cells with an UNKNOWN 4-neighbour."""
        unknown = self.cells == UNKNOWN
        touches = np.zeros_like(unknown)
        touches[1:, :] |= unknown[:-1, :]
        touches[:-1, :] |= unknown[1:, :]
        touches[:, 1:] |= unknown[:, :-1]
        touches[:, :-1] |= unknown[:, 1:]
        return (self.cells == FREE) & touches
