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

from core.grid import cells_of
from core.types import Grid, Mask, Points2D, Scan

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
    def of(cls, size: int, index: type) -> _Workspace:
        floats = [np.empty(size) for _ in range(3)]
        return cls(floats[0], np.empty(size, dtype=bool), floats[1], floats[2],
                   np.empty(size, dtype=index), np.empty(size, dtype=index))  # fmt: skip

    def view(self, shape: tuple[int, int]) -> _Workspace:
        """Contiguous ``shape`` views on the front of each buffer."""
        size = shape[0] * shape[1]
        return _Workspace(*(array[:size].reshape(shape) for array in
                            (self.fraction, self.inside, self.x, self.y, self.cols, self.rows)))  # fmt: skip


def _distinct(values: np.ndarray) -> np.ndarray:
    """``np.unique(values)`` by sorting: numpy 2's hash-based ``unique`` is ten times slower here."""
    ordered = np.sort(values)
    keep = np.empty(len(ordered), dtype=bool)
    keep[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]


BLOCK = 8
"""Side of the blocks in which :class:`_UnknownBlocks` counts unknown cells [cells]."""


@dataclass
class _UnknownBlocks:
    """How many UNKNOWN cells each ``BLOCK`` x ``BLOCK`` block of ``cells`` holds.

    A ray all of whose samples lie in blocks without UNKNOWN cells cannot change the
    map, so :meth:`BeliefMap.apply_scan` skips it. A ray's samples lie on the segment
    from its origin to its endpoint, so within that segment's bounding box; the box is
    grown by a cell on each side to absorb rounding, then clipped to the grid exactly as
    samples are, so the test never skips a ray that would have marked a cell.
    """

    cells: Grid
    counts: npt.NDArray[np.int64]
    table: np.ndarray | None = None

    @classmethod
    def count(cls, cells: Grid) -> _UnknownBlocks:
        height, width = cells.shape
        padded = np.zeros((-(-height // BLOCK) * BLOCK, -(-width // BLOCK) * BLOCK), dtype=bool)
        padded[:height, :width] = cells == UNKNOWN
        rows, cols = padded.shape[0] // BLOCK, padded.shape[1] // BLOCK
        return cls(cells, padded.reshape(rows, BLOCK, cols, BLOCK).sum(axis=(1, 3), dtype=np.int64))

    def may_hold_unknown(self, origins: Points2D, endpoints: Points2D) -> npt.NDArray[np.bool_]:
        """``(R,)`` True for each ray whose bounding box touches a block with UNKNOWN cells."""
        rows, cols = self.counts.shape
        # Block of a clipped cell = the clipped block of the point: floor(v / BLOCK) is exact.
        low = np.floor((np.minimum(origins, endpoints).T - 1.0) * (1.0 / BLOCK))
        high = np.floor((np.maximum(origins, endpoints).T + 1.0) * (1.0 / BLOCK))
        col_low = np.clip(low[0], 0, cols - 1).astype(np.intp)
        row_low = np.clip(low[1], 0, rows - 1).astype(np.intp)
        col_high = np.clip(high[0], 0, cols - 1).astype(np.intp) + 1
        row_high = np.clip(high[1], 0, rows - 1).astype(np.intp) + 1
        flat = self._table()
        stride = cols + 1
        row_low *= stride
        row_high *= stride
        # Unknown-holding blocks in the box, from the summed-area table's four corners.
        inside = flat[row_high + col_high] - flat[row_low + col_high] - flat[row_high + col_low]
        return inside + flat[row_low + col_low] > 0

    def _table(self) -> np.ndarray:
        """The flat summed-area table of "block holds UNKNOWN cells", rebuilt when a block empties."""
        if self.table is None:
            rows, cols = self.counts.shape
            table = np.zeros((rows + 1, cols + 1), dtype=np.int64)
            np.cumsum(np.cumsum(self.counts > 0, axis=0), axis=1, out=table[1:, 1:])
            self.table = table.reshape(-1)
        return self.table

    def forget(self, fresh: np.ndarray) -> None:
        """Count the cells at flat indices ``fresh`` (unique, formerly UNKNOWN) as known."""
        if len(fresh):
            width = self.cells.shape[1]
            blocks = (fresh // width) // BLOCK * self.counts.shape[1] + (fresh % width) // BLOCK
            counts = self.counts.reshape(-1)
            np.subtract.at(counts, blocks, 1)
            emptied = blocks[counts[blocks] == 0]
            if len(emptied) and self.table is not None:
                # A block that just lost its last unknown cell leaves every sum below and right of it.
                table = self.table.reshape(self.counts.shape[0] + 1, self.counts.shape[1] + 1)
                for block in _distinct(emptied).tolist():
                    row, col = divmod(block, self.counts.shape[1])
                    table[row + 1 :, col + 1 :] -= 1


@dataclass
class BeliefMap:
    """An ``(H, W)`` occupancy grid of UNKNOWN / FREE / OCCUPIED cells.

    Attributes:
        cells: ``(H, W)`` uint8 grid, row = y, column = x.
    """

    cells: Grid = field(repr=False)
    _buffers: _Workspace | None = field(default=None, init=False, repr=False, compare=False)
    _blocks: _UnknownBlocks | None = field(default=None, init=False, repr=False, compare=False)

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
        twin = BeliefMap(self.cells.copy())
        twin._buffers = self._buffers  # scratch space only, never state
        if self._blocks is not None and self._blocks.cells is self.cells:
            twin._blocks = _UnknownBlocks(twin.cells, self._blocks.counts.copy())
        return twin

    def apply_scan(self, scan: Scan) -> int:
        """Mark what ``scan`` saw: cells along each ray FREE, each hit cell OCCUPIED.

        Samples every ``RAY_SAMPLE_STEP`` along each ray, vectorised over all rays and
        samples at once. Rays whose cells are all known already are skipped (see
        :class:`_UnknownBlocks`); for the others the samples are computed with the same
        float operations as always, so the cells come out identical. ``cells`` must change
        only through this method once it has been called (or call :meth:`cells_changed`).

        Returns:
            How many cells went from UNKNOWN to known.
        """
        if not self.cells.flags.c_contiguous:
            self.cells = np.ascontiguousarray(self.cells)
        blocks = self._unknown_blocks()
        active = blocks.may_hold_unknown(scan.origins, scan.endpoints)
        fresh = self._mark_free(scan.origins[active], scan.endpoints[active], scan.hits[active])
        newly_known = len(fresh)
        blocks.forget(fresh)
        if scan.hits.any():
            height, width = self.cells.shape
            hit = scan.hits
            # Per axis, the float operations of endpoint + HIT_NUDGE * delta / length.
            origin, end = scan.origins[hit].T, scan.endpoints[hit].T  # (2, K)
            delta = end - origin
            lengths = np.sqrt(delta[0] * delta[0] + delta[1] * delta[1])
            safe = np.where(lengths > 0, lengths, 1.0)
            nudged_x = end[0] + HIT_NUDGE * (delta[0] / safe)
            nudged_y = end[1] + HIT_NUDGE * (delta[1] / safe)
            # A hit on the map's boundary wall lands outside the grid: nothing to mark.
            on_map = (nudged_x >= 0) & (nudged_x < width) & (nudged_y >= 0) & (nudged_y < height)
            hit_cells = np.floor(nudged_y[on_map]).astype(np.intp) * width + np.floor(nudged_x[on_map]).astype(np.intp)
            flat_cells = self.cells.reshape(-1)
            fresh = _distinct(hit_cells[flat_cells[hit_cells] == UNKNOWN])
            newly_known += len(fresh)
            blocks.forget(fresh)
            flat_cells[hit_cells] = OCCUPIED
        return newly_known

    def cells_changed(self) -> None:
        """Say that ``cells`` was written directly: the next scan recounts the unknown cells."""
        self._blocks = None

    def _mark_free(self, origins: Points2D, endpoints: Points2D, hits: np.ndarray) -> np.ndarray:
        """Mark every UNKNOWN cell along the rays FREE; return those cells' flat indices (unique)."""
        cells = self.cells
        height, width = cells.shape
        flat_cells = cells.reshape(-1)
        if len(origins) == 0:
            return np.zeros(0, dtype=np.intp)
        delta = endpoints - origins
        lengths = np.linalg.norm(delta, axis=1)
        longest = float(lengths.max())
        samples = int(np.ceil(longest / RAY_SAMPLE_STEP)) + 1
        distance = np.arange(samples) * RAY_SAMPLE_STEP  # (S,) along the ray
        safe = np.where(lengths > 0, lengths, 1.0)
        work = self._workspace(samples, len(origins))
        fraction = np.divide(distance[:, None], safe[None, :], out=work.fraction)  # (S, R)
        # A ray that hit stops just short of the hit point; one that did not reaches its end.
        limit = np.where(hits, 1.0 - 1e-9, 1.0)
        inside = np.less(fraction, limit[None, :], out=work.inside)
        # Rays that stay more than a cell inside the map need no clipping.
        along_x, along_y = origins.reshape(-1)[0::2], origins.reshape(-1)[1::2]
        clip = bool(
            along_x.min() - longest < 1 or along_y.min() - longest < 1
            or along_x.max() + longest > width - 1 or along_y.max() + longest > height - 1
        )  # fmt: skip
        cols = self._axis_cells(fraction, delta[:, 0], origins[:, 0], width, clip, work.x, work.cols)
        rows = self._axis_cells(fraction, delta[:, 1], origins[:, 1], height, clip, work.y, work.rows)
        rows *= width
        rows += cols
        # Sample 0 (the origin) is inside every ray; samples past a ray's end repeat it, which
        # marks nothing new and is cheaper than compacting the (S, R) array.
        np.copyto(rows, rows[:1], where=~inside)
        misses = ~hits
        fresh = []
        for flat in (rows.reshape(-1), self._flat_cells(endpoints[misses, 0], endpoints[misses, 1])):
            fresh.append(flat[np.flatnonzero(flat_cells[flat] == UNKNOWN)])
            flat_cells[fresh[-1]] = FREE
        return _distinct(np.concatenate(fresh))

    def _unknown_blocks(self) -> _UnknownBlocks:
        if self._blocks is None or self._blocks.cells is not self.cells:
            self._blocks = _UnknownBlocks.count(self.cells)
        return self._blocks

    @staticmethod
    def _axis_cells(fraction: np.ndarray, delta: np.ndarray, origin: np.ndarray, size: int, clip: bool,
                    coordinate: np.ndarray, index: np.ndarray) -> np.ndarray:  # fmt: skip
        """``clip(floor(origin + fraction * delta))`` along one axis, into the given buffers.

        The same float operations as :func:`cells_of` on ``origin + fraction * delta``;
        truncation equals ``floor`` once clipped (they differ only on ``(-1, 0)``, which clips to 0).
        ``clip`` False says every point is known to lie on the grid.
        """
        np.multiply(fraction, delta[None, :], out=coordinate)
        coordinate += origin[None, :]
        np.copyto(index, coordinate, casting="unsafe")
        if clip:
            np.clip(index, 0, size - 1, out=index)
        return index

    def _flat_cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat indices of the cells holding points ``(x, y)``, clipped to the grid as :func:`cells_of`."""
        rows, cols = cells_of(np.column_stack([x, y]), self.cells.shape)
        return rows * self.cells.shape[1] + cols

    def _workspace(self, samples: int, rays: int) -> _Workspace:
        """Buffers for a scan of ``rays`` rays x ``samples`` samples, kept between scans:
        fresh arrays this size cost more in page faults than the arithmetic."""
        work = self._buffers
        if work is None or work.fraction.size < samples * rays:
            index = np.int32 if self.cells.size < 2**31 else np.int64
            work = self._buffers = _Workspace.of(samples * rays, index)
        return work.view((samples, rays))

    def frontier_mask(self) -> Mask:
        """``(H, W)`` True on FREE cells with an UNKNOWN 4-neighbour."""
        unknown = self.cells == UNKNOWN
        touches = np.zeros_like(unknown)
        touches[1:, :] |= unknown[:-1, :]
        touches[:-1, :] |= unknown[1:, :]
        touches[:, 1:] |= unknown[:, :-1]
        touches[:, :-1] |= unknown[:, 1:]
        return (self.cells == FREE) & touches
