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
class _Workspace:
    """Scratch ``(S, R)`` arrays of :meth:`BeliefMap.apply_scan` (S samples by R rays)."""

    fraction: np.ndarray
    inside: np.ndarray
    x: np.ndarray
    y: np.ndarray
    cols: np.ndarray
    rows: np.ndarray

    @classmethod
    def of(cls, shape: tuple[int, int]) -> _Workspace:
        floats = [np.empty(shape) for _ in range(3)]
        return cls(floats[0], np.empty(shape, dtype=bool), floats[1], floats[2],
                   np.empty(shape, dtype=np.intp), np.empty(shape, dtype=np.intp))  # fmt: skip


@dataclass
class BeliefMap:
    """An ``(H, W)`` occupancy grid of UNKNOWN / FREE / OCCUPIED cells.

    Attributes:
        cells: ``(H, W)`` uint8 grid, row = y, column = x.
    """

    cells: Grid = field(repr=False)
    _buffers: _Workspace | None = field(default=None, init=False, repr=False, compare=False)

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

        Samples every ``RAY_SAMPLE_STEP`` along each ray, vectorised over all rays and
        samples at once; x and y are kept in separate ``(R, S)`` arrays and cells are
        addressed by flat index (an ``(R, S, 2)`` broadcast costs ten times more).

        Returns:
            How many cells went from UNKNOWN to known.
        """
        if not self.cells.flags.c_contiguous:
            self.cells = np.ascontiguousarray(self.cells)
        cells = self.cells
        height, width = cells.shape
        flat_cells = cells.reshape(-1)
        origins = scan.origins
        delta = scan.endpoints - origins
        lengths = np.linalg.norm(delta, axis=1)
        longest = lengths.max(initial=0.0)
        window = self._window(origins, longest)
        before = int(np.count_nonzero(cells[window] == UNKNOWN))
        samples = int(np.ceil(longest / RAY_SAMPLE_STEP)) + 1
        distance = np.arange(samples) * RAY_SAMPLE_STEP  # (S,) along the ray
        safe = np.where(lengths > 0, lengths, 1.0)
        work = self._workspace(samples, len(origins))
        fraction = np.divide(distance[:, None], safe[None, :], out=work.fraction)  # (S, R)
        # A ray that hit stops just short of the hit point; one that did not reaches its end.
        limit = np.where(scan.hits, 1.0 - 1e-9, 1.0)
        inside = np.less(fraction, limit[None, :], out=work.inside)
        # Rays that stay more than a cell inside the map need no clipping.
        clip = window[0].start == 0 or window[1].start == 0 or window[0].stop == height or window[1].stop == width
        cols = self._axis_cells(fraction, delta[:, 0], origins[:, 0], width, clip, work.x, work.cols)
        rows = self._axis_cells(fraction, delta[:, 1], origins[:, 1], height, clip, work.y, work.rows)
        rows *= width
        rows += cols
        misses = ~scan.hits
        flat = np.concatenate([rows[inside], self._flat_cells(scan.endpoints[misses, 0], scan.endpoints[misses, 1])])
        seen = flat_cells[flat]
        flat_cells[flat] = np.where(seen == OCCUPIED, OCCUPIED, FREE)
        if scan.hits.any():
            direction = delta[scan.hits] / safe[scan.hits, None]
            nudged = scan.endpoints[scan.hits] + HIT_NUDGE * direction
            # A hit on the map's boundary wall lands outside the grid: nothing to mark.
            on_map = (nudged[:, 0] >= 0) & (nudged[:, 0] < width) & (nudged[:, 1] >= 0) & (nudged[:, 1] < height)
            flat_cells[self._flat_cells(nudged[on_map, 0], nudged[on_map, 1])] = OCCUPIED
        return before - int(np.count_nonzero(cells[window] == UNKNOWN))

    @staticmethod
    def _axis_cells(fraction: np.ndarray, delta: np.ndarray, origin: np.ndarray, size: int, clip: bool,
                    coordinate: np.ndarray, index: np.ndarray) -> np.ndarray:  # fmt: skip
        """``clip(floor(origin + fraction * delta))`` along one axis, into the given buffers.

        The same float operations as :func:`cells_of` on ``origin + fraction * delta``;
        truncation equals ``floor`` once clipped (they differ only on ``(-1, 0)``, which clips to 0).
        ``clip`` False says every point is known to lie on the grid.
        """
        np.multiply(fraction, delta[None, :], out=coordinate)
        np.add(coordinate, origin[None, :], out=index, casting="unsafe")  # the float sum, truncated
        if clip:
            np.clip(index, 0, size - 1, out=index)
        return index

    def _flat_cells(self, x: np.ndarray, y: np.ndarray) -> npt.NDArray[np.intp]:
        """Flat indices of the cells holding points ``(x, y)``, clipped to the grid as :func:`cells_of`."""
        rows, cols = cells_of(np.column_stack([x, y]), self.cells.shape)
        return rows * self.cells.shape[1] + cols

    def _workspace(self, samples: int, rays: int) -> _Workspace:
        """Buffers for a scan of ``rays`` rays x ``samples`` samples, kept between scans:
        fresh arrays this size cost more in page faults than the arithmetic."""
        work = self._buffers
        if work is None or work.fraction.shape != (samples, rays):
            work = self._buffers = _Workspace.of((samples, rays))
        return work

    def _window(self, origins: Points2D, reach: float) -> tuple[slice, slice]:
        """The rows and columns within ``reach`` (plus a cell) of any of ``origins``: all a scan can touch."""
        if len(origins) == 0:
            return slice(0, 0), slice(0, 0)
        low = np.floor(origins.min(axis=0) - reach - 1.0)
        high = np.ceil(origins.max(axis=0) + reach + 2.0)
        height, width = self.cells.shape
        cols = slice(int(np.clip(low[0], 0, width)), int(np.clip(high[0], 0, width)))
        rows = slice(int(np.clip(low[1], 0, height)), int(np.clip(high[1], 0, height)))
        return rows, cols

    def frontier_mask(self) -> Mask:
        """``(H, W)`` True on FREE cells with an UNKNOWN 4-neighbour."""
        unknown = self.cells == UNKNOWN
        touches = np.zeros_like(unknown)
        touches[1:, :] |= unknown[:-1, :]
        touches[:-1, :] |= unknown[1:, :]
        touches[:, 1:] |= unknown[:, :-1]
        touches[:, :-1] |= unknown[:, 1:]
        return (self.cells == FREE) & touches
