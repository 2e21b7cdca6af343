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

from core.types import Grid, Mask, Scan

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


def _clip_in_place(index: np.ndarray, high: np.ndarray | int) -> None:
    """``np.clip(index, 0, high, out=index)`` for integer ``index``, without np.clip's Python wrapper."""
    np.maximum(index, 0, out=index)
    np.minimum(index, high, out=index)


BLOCK = 8
"""Side of the blocks in which :class:`_UnknownBlocks` counts unknown cells [cells]."""

FINE = 2
"""Side of the fine blocks of :attr:`_UnknownBlocks.pairs` [cells]."""

STRIDE = 3
"""Samples from one anchor to the next along a ray (:meth:`BeliefMap._mark_free`). Fewer
than ``2 * FINE`` samples of half a cell apart, the cells between two anchors span at
most ``FINE + 1`` columns and rows, so at most two fine blocks of each."""


def _pair_counts(cells: Grid) -> npt.NDArray[np.int32]:
    """``(R + 1, C + 1)`` for R x C fine blocks: entry ``[i, j]`` counts the UNKNOWN cells in
    the 2 x 2 fine blocks ``i - 1, i`` by ``j - 1, j`` (those outside the grid hold none)."""
    height, width = cells.shape
    rows, cols = -(-height // FINE), -(-width // FINE)
    unknown = np.zeros((rows * FINE, cols * FINE), dtype=bool)
    unknown[:height, :width] = cells == UNKNOWN
    fine = np.zeros((rows + 2, cols + 2), dtype=np.int32)
    inner = fine[1:-1, 1:-1]
    for row in range(FINE):  # strided sums: a sum over small reshaped axes is slow in numpy
        for col in range(FINE):
            inner += unknown[row::FINE, col::FINE]
    return fine[:-1, :-1] + fine[1:, :-1] + fine[:-1, 1:] + fine[1:, 1:]


@dataclass
class _UnknownBlocks:
    """How many UNKNOWN cells each ``BLOCK`` x ``BLOCK`` block of ``cells`` holds.

    A ray all of whose samples lie in blocks without UNKNOWN cells cannot change the
    map, so :meth:`BeliefMap.apply_scan` skips it. A ray's samples lie on the segment
    from its origin to its endpoint, so within that segment's bounding box; the box is
    grown by a cell on each side to absorb rounding, then clipped to the grid exactly as
    samples are, so the test never skips a ray that would have marked a cell.

    ``pairs`` (see :func:`_pair_counts`) counts them finer, per 2 x 2 of ``FINE``-cell
    blocks, for the stretches of a ray that :meth:`BeliefMap._mark_free` skips. Both
    counts change only through :meth:`forget`, cell by cell, so they stay exact.
    """

    cells: Grid
    counts: npt.NDArray[np.int64]
    pairs: npt.NDArray[np.int32]
    table: np.ndarray | None = None

    @classmethod
    def count(cls, cells: Grid) -> _UnknownBlocks:
        height, width = cells.shape
        padded = np.zeros((-(-height // BLOCK) * BLOCK, -(-width // BLOCK) * BLOCK), dtype=bool)
        padded[:height, :width] = cells == UNKNOWN
        rows, cols = padded.shape[0] // BLOCK, padded.shape[1] // BLOCK
        counts = padded.reshape(rows, BLOCK, cols, BLOCK).sum(axis=(1, 3), dtype=np.int64)
        return cls(cells, counts, _pair_counts(cells))

    def copy_for(self, cells: Grid) -> _UnknownBlocks:
        """The same counts, for a copy of the cells."""
        return _UnknownBlocks(cells, self.counts.copy(), self.pairs.copy())

    def may_hold_unknown(self, low: np.ndarray, high: np.ndarray) -> npt.NDArray[np.bool_]:
        """``(R,)`` True for each box, corners ``(2, R)`` low and high (x, then y), that touches
        a block with UNKNOWN cells once grown by a cell (a ray's box: its end points')."""
        rows, cols = self.counts.shape
        last = np.array([[cols - 1], [rows - 1]], dtype=np.float64)
        # Block of a clipped cell = the clipped block of the point: floor(v / BLOCK) is exact.
        # np.minimum(np.maximum(...)) is np.clip without its Python wrapper (a zero's sign aside, lost in astype)
        first_block = np.minimum(np.maximum(np.floor((low - 1.0) * (1.0 / BLOCK)), 0.0), last).astype(np.intp)
        last_block = np.minimum(np.maximum(np.floor((high + 1.0) * (1.0 / BLOCK)), 0.0), last).astype(np.intp)
        last_block += 1
        stride = cols + 1
        first_block[1] *= stride
        last_block[1] *= stride
        col_low, row_low = first_block
        col_high, row_high = last_block
        flat = self._table()
        # Unknown-holding blocks in the box, from the summed-area table's four corners.
        inside = flat.take(row_high + col_high) - flat.take(row_low + col_high) - flat.take(row_high + col_low)
        return inside + flat.take(row_low + col_low) > 0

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
            row, col = np.divmod(fresh, self.cells.shape[1])
            blocks = row // BLOCK * self.counts.shape[1] + col // BLOCK
            counts = self.counts.reshape(-1)
            np.subtract.at(counts, blocks, 1)
            # a cell of fine block (r, c) counts in the pairs [r, c], [r + 1, c], [r, c + 1], [r + 1, c + 1]
            stride = self.pairs.shape[1]
            fine = row // FINE * stride + col // FINE
            touched = (fine[:, None] + np.array([0, 1, stride, stride + 1])).reshape(-1)
            np.subtract.at(self.pairs.reshape(-1), touched, np.int32(1))  # an int32 1: ufunc.at's fast path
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
            twin._blocks = self._blocks.copy_for(twin.cells)
        return twin

    def apply_scan(self, scan: Scan) -> int:
        """Mark what ``scan`` saw: cells along each ray FREE, each hit cell OCCUPIED.

        Samples every ``RAY_SAMPLE_STEP`` along each ray, vectorised over all rays and
        samples at once. Rays whose cells are all known already are skipped (see
        :class:`_UnknownBlocks`), and so are stretches of a ray whose cells are
        (:meth:`_mark_free`); the samples left are computed with the same float operations
        as always, so the cells come out identical. ``cells`` must change only through
        this method once it has been called (or call :meth:`cells_changed`).

        Returns:
            How many cells went from UNKNOWN to known.
        """
        if not self.cells.flags.c_contiguous:
            self.cells = np.ascontiguousarray(self.cells)
        blocks = self._unknown_blocks()
        height, width = self.cells.shape
        flat_cells = self.cells.reshape(-1)
        # (2, R) arrays, x then y: numpy is slow on a last axis of two
        origins, endpoints = np.ascontiguousarray(scan.origins.T), np.ascontiguousarray(scan.endpoints.T)
        delta = endpoints - origins
        lengths = np.sqrt(delta[0] * delta[0] + delta[1] * delta[1])  # np.linalg.norm's float operations
        safe = np.where(lengths > 0, lengths, 1.0)
        active = np.flatnonzero(blocks.may_hold_unknown(np.minimum(origins, endpoints), np.maximum(origins, endpoints)))
        fresh = self._mark_free(
            origins.take(active, axis=1), delta.take(active, axis=1), endpoints.take(active, axis=1),
            lengths.take(active), scan.hits.take(active),
        )  # fmt: skip
        hit = np.flatnonzero(scan.hits)
        if len(hit):
            # the float operations of endpoint + HIT_NUDGE * delta / length, per axis
            nudged = endpoints.take(hit, axis=1) + HIT_NUDGE * (delta.take(hit, axis=1) / safe.take(hit))
            # A hit on the map's boundary wall lands outside the grid: nothing to mark.
            on_map = (nudged[0] >= 0) & (nudged[0] < width) & (nudged[1] >= 0) & (nudged[1] < height)
            hit_cell = np.floor(nudged[:, on_map]).astype(np.intp)
            hit_cells = hit_cell[1] * width + hit_cell[0]
            fresh_hits = _distinct(hit_cells[flat_cells.take(hit_cells) == UNKNOWN])
            flat_cells[hit_cells] = OCCUPIED
            if len(fresh_hits):  # none of them is in ``fresh``: those are FREE now
                fresh = np.concatenate([fresh, fresh_hits])
        blocks.forget(fresh)  # once for both: nothing reads the counts in between
        return len(fresh)

    def cells_changed(self) -> None:
        """Say that ``cells`` was written directly: the next scan recounts the unknown cells."""
        self._blocks = None

    def _mark_free(
        self, origins: np.ndarray, delta: np.ndarray, endpoints: np.ndarray, lengths: np.ndarray, hits: np.ndarray
    ) -> np.ndarray:
        """Mark every UNKNOWN cell along the rays FREE; return those cells' flat indices (unique).

        Args:
            origins: ``(2, R)`` ray origins, x then y.
            delta: ``(2, R)`` endpoint minus origin.
            endpoints: ``(2, R)`` ray endpoints.
            lengths: ``(R,)`` the rays' lengths.
            hits: ``(R,)`` True where the ray stopped at an obstacle.

        Sample k of a ray is ``origin + fraction * delta`` with ``fraction = k *
        RAY_SAMPLE_STEP / length`` (per axis, rounded after each operation), in the cell of
        the clipped floor. Rounding is monotone, so each coordinate is monotone in the
        fraction, and the samples between two anchors (every ``STRIDE``-th sample, the
        last capped at fraction 1, the ray's end) lie in the cells between the anchors'
        cells: at most two fine blocks across and down from the lesser corner. Where that
        2 x 2 of fine blocks holds no UNKNOWN cell (``_UnknownBlocks.pairs``) the stretch is
        skipped; the samples of the others are computed with exactly those float
        operations, so the cells come out identical.
        """
        height, width = self.cells.shape
        flat_cells = self.cells.reshape(-1)
        rays = len(lengths)
        if rays == 0:
            return np.zeros(0, dtype=np.intp)
        longest = float(lengths.max())
        safe = np.where(lengths > 0, lengths, 1.0)
        samples = int(np.ceil(longest / RAY_SAMPLE_STEP)) + 1
        # A ray that hit stops just short of the hit point; one that did not reaches its end.
        limit = np.where(hits, 1.0 - 1e-9, 1.0)
        last = np.array([[width - 1], [height - 1]])
        # Rays that stay more than a cell inside the map need no clipping.
        low, high = origins.min(axis=1).tolist(), origins.max(axis=1).tolist()
        clip = bool(low[0] - longest < 1 or low[1] - longest < 1
                    or high[0] + longest > width - 1 or high[1] + longest > height - 1)  # fmt: skip
        # ---- anchors, and the stretches between them that may reach an UNKNOWN cell ----
        anchor = np.arange(0, samples + STRIDE, STRIDE)  # (A,), one past the last sample
        at = np.minimum((anchor * RAY_SAMPLE_STEP)[:, None] / safe, 1.0)  # (A, R)
        spot = (at * delta[:, None] + origins[:, None]).astype(np.intp)  # (2, A, R)
        if clip:
            _clip_in_place(spot, last[..., None])
        spot >>= FINE.bit_length() - 1
        corner = np.minimum(spot[:, :-1], spot[:, 1:])  # (2, A - 1, R) each stretch's lesser fine block
        pairs = self._unknown_blocks().pairs
        corner[1] += 1
        corner[1] *= pairs.shape[1]
        corner[0] += 1
        wanted = pairs.reshape(-1).take(corner[1] + corner[0]) > 0
        wanted &= at[:-1] < limit  # a stretch whose first sample is past the ray's end holds none
        # ---- their samples ----
        if 2 * np.count_nonzero(wanted) > wanted.size:  # mostly unknown (a first scan): every sample
            flat = self._all_samples(origins, delta, safe, limit, samples, clip)
        else:
            stretch, ray = np.divmod(np.flatnonzero(wanted), rays)
            k = anchor.take(stretch) + np.arange(STRIDE)[:, None]  # (STRIDE, K)
            fraction = (k * RAY_SAMPLE_STEP) / safe.take(ray)
            inside = fraction < limit.take(ray)
            point = fraction * delta.take(ray, axis=1)[:, None]  # (2, STRIDE, K)
            point += origins.take(ray, axis=1)[:, None]
            # truncation equals floor once clipped (they differ only on (-1, 0), which clips to 0)
            cell = point.astype(np.intp)
            if clip:
                _clip_in_place(cell, last[..., None])
            flat = cell[1] * width
            flat += cell[0]
            flat = flat[inside]
        fresh = flat[flat_cells.take(flat) == UNKNOWN]
        flat_cells[fresh] = FREE
        # a ray that did not hit also marks the cell of its end point
        end = np.floor(endpoints[:, ~hits]).astype(np.intp)
        _clip_in_place(end, last)
        end_cells = end[1] * width + end[0]
        fresh_ends = end_cells[flat_cells.take(end_cells) == UNKNOWN]
        flat_cells[fresh_ends] = FREE
        return _distinct(np.concatenate([fresh, fresh_ends]))

    def _all_samples(
        self, origins: np.ndarray, delta: np.ndarray, safe: np.ndarray, limit: np.ndarray, samples: int, clip: bool
    ) -> np.ndarray:
        """Flat cells of every sample of every ray, in ``(samples, R)`` buffers kept between
        scans (fresh arrays this size cost more in page faults than the arithmetic); the
        same float operations as the stretches'. Samples past a ray's end repeat its origin."""
        height, width = self.cells.shape
        work = self._workspace(samples, len(safe))
        distance = np.arange(samples) * RAY_SAMPLE_STEP
        fraction = np.divide(distance[:, None], safe[None, :], out=work.fraction)
        inside = np.less(fraction, limit[None, :], out=work.inside)
        cells = []
        for axis, size, coordinate, index in ((0, width, work.x, work.cols), (1, height, work.y, work.rows)):
            np.multiply(fraction, delta[axis][None, :], out=coordinate)
            coordinate += origins[axis][None, :]
            np.copyto(index, coordinate, casting="unsafe")  # truncation: floor once clipped
            if clip:
                _clip_in_place(index, size - 1)
            cells.append(index)
        cols, rows = cells
        rows *= width
        rows += cols
        np.copyto(rows, rows[:1], where=~inside)  # sample 0, the origin, is inside every ray
        return rows.reshape(-1)

    def _unknown_blocks(self) -> _UnknownBlocks:
        if self._blocks is None or self._blocks.cells is not self.cells:
            self._blocks = _UnknownBlocks.count(self.cells)
        return self._blocks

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
