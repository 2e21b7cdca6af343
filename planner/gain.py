"""Visibility gain V and metric gain M = V / d (paper section II-B).

V(p) is read here as the share of the sensor disc (radius R_s around ``p``) that is
UNKNOWN now and that a 360 deg scan from ``p`` would see: seen unknown cells divided
by the number of cells in the disc. The issue's wording ("fraction of UNKNOWN cells
inside the disc that a scan would see") would divide by the unknown cells instead; that
gives a disc with a single visible unknown cell the same gain as an all-unknown disc,
and the pack would chase single cells. With the disc as denominator an all-unknown,
obstacle-free disc still gives V ~ 1 and a fully known disc V = 0.

Rays are traced on the belief map: known OCCUPIED cells and the map's outside block
them, UNKNOWN and FREE cells are transparent (optimistic, like the paths).
"""

from __future__ import annotations

import functools
import math
from itertools import repeat
from typing import cast

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix

from core.types import Points2D
from planner.belief import FREE, OCCUPIED, UNKNOWN, BeliefMap

RAY_STEP = 0.5
"""Spacing of the samples along a gain ray [cells]; half a cell, as the belief's rasteriser."""

RAY_ARC_SPACING = 0.5
"""Spacing of neighbouring rays at the rim of the disc [cells], so every rim cell is sampled."""

MIN_TRAVEL = 1.0
"""Shortest distance the metric gain divides by [map units]. A candidate closer than one
cell is priced as one cell away: V / 0 would make staying put infinitely attractive."""

SWEEP_STEP = 0.25
"""Spacing of the scans :meth:`VisibilityGain.claim_path` counts along a path [sensor radii]: the
discs overlap so densely that their union is within a few cells of the swept capsule."""

_TRANSPARENT, _UNKNOWN, _BLOCKED = np.uint8(0), np.uint8(1), np.uint8(2)
_CODE_OF = np.zeros(3, dtype=np.uint8)  # belief cell state -> ray code
_CODE_OF[[UNKNOWN, FREE, OCCUPIED]] = _UNKNOWN, _TRANSPARENT, _BLOCKED


WINDOWS_REMEMBERED = 65_536
"""Most sensor windows a :class:`GainMemory` keeps (about 25 MB for R_s = 20); a full
memory is emptied, which costs only recomputation."""


class GainMemory:
    """V of the sensor windows already traced, by their exact content, kept between beliefs.

    V(p) is a function of the ray codes of the cells its rays cross, around the cell holding
    ``p``, and nothing else (every ray, the disc and the count are relative to that cell), so
    a window whose codes are the same has the same V, wherever and whenever it is. The key
    is those codes, 2 bits each, packed four to a byte: exact, and a quarter of the bytes to hash.
    Between two planning iterations most of the map does not change:
    over the first 40 iterations of 14 robots on paper-dense, 37 % of the cells traced had
    been traced before with the same window.
    """

    def __init__(self) -> None:
        self._tables: dict[float, dict[bytes, float]] = {}

    def table(self, sensing_range: float) -> dict[bytes, float]:
        """The windows remembered for R_s = ``sensing_range`` (their size and rays depend on it)."""
        table = self._tables.setdefault(float(sensing_range), {})
        if len(table) > WINDOWS_REMEMBERED:
            table.clear()
        return table


class VisibilityGain:
    """Evaluates V(p) for batches of points on one belief map.

    Build it once per belief (it pads a copy of the grid) and call it for every batch
    of candidates. The rays are traced from the centre of the cell holding ``p``, so
    each ray's sequence of cells is the same for every point and is precomputed once;
    a call is then one gather, a first-blocking-cell search along the rays and one
    scatter. V depends only on the cell holding ``p``, so each cell's gain is
    computed once per belief and remembered: the DFS asks for the same cells again
    and again (fallback rings, other parents, other start robots).

    Args:
        belief: the pack's map; it is copied, later changes are not seen.
        sensing_range: R_s in the paper [map units].
        memory: windows traced on earlier beliefs (:class:`GainMemory`), to reuse and extend.
    """

    def __init__(self, belief: BeliefMap, sensing_range: float, memory: GainMemory | None = None) -> None:
        self.sensing_range = float(sensing_range)
        reach = int(math.ceil(self.sensing_range)) + 1
        self._pad = reach + 1
        height, width = belief.cells.shape
        # the map's outside blocks rays: a frame of BLOCKED around the cells' codes
        codes = np.full((height + 2 * self._pad, width + 2 * self._pad), _BLOCKED, dtype=np.uint8)
        np.take(_CODE_OF, belief.cells, out=codes[self._pad : -self._pad, self._pad : -self._pad])
        self._codes = codes.ravel()
        self._shape = belief.cells.shape
        self._padded_width = belief.cells.shape[1] + 2 * self._pad
        ray_cells = _ray_cells(self.sensing_range)  # (rays, S, 2) cell offsets (dx, dy)
        self._flat_offsets = ray_cells[..., 1] * self._padded_width + ray_cells[..., 0]
        self._cell_samples, self._disc_cells = _window(self.sensing_range)
        self._steps = np.arange(ray_cells.shape[1])
        self._known: dict[int, float] = {}  # padded flat index of a cell -> its V
        self._windows = memory.table(self.sensing_range) if memory is not None else None
        self._key_offsets = _crossed(self.sensing_range, self._padded_width)
        reach = int(math.ceil(self.sensing_range)) + 1
        window_y, window_x = np.divmod(np.arange((2 * reach + 1) ** 2), 2 * reach + 1)
        self._window_offsets = (window_y - reach) * self._padded_width + (window_x - reach)
        self._seen: dict[int, npt.NDArray[np.intp]] = {}  # padded flat index of a cell -> the cells it sees

    def __call__(self, points: Points2D) -> npt.NDArray[np.float64]:
        """``(M,)`` visibility gain of each of the ``(M, 2)`` points, in [0, 1].

        Points outside the map get 0.
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        gains = np.zeros(len(points))
        height, width = self._shape
        inside = (points[:, 0] >= 0) & (points[:, 0] < width) & (points[:, 1] >= 0) & (points[:, 1] < height)
        if not inside.any():
            return gains
        cells = np.floor(points[inside]).astype(np.intp)
        origin = (cells[:, 1] + self._pad) * self._padded_width + (cells[:, 0] + self._pad)
        known = self._known
        missing = np.unique([o for o in origin.tolist() if o not in known])
        if len(missing):
            known.update(zip(missing.tolist(), self._remembered_or_traced(missing).tolist(), strict=True))
        gains[inside] = list(map(known.__getitem__, origin.tolist()))
        return gains

    def _remembered_or_traced(self, origin: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
        """``(M,)`` V of the cells at padded flat indices ``origin``: from the memory where
        the same window was traced before, else traced now (and remembered)."""
        windows = self._windows
        if windows is None:
            return self._trace(origin)
        codes = self._codes[origin[:, None, None] + self._key_offsets[None]]  # (M, 4, C / 4), each < 4
        content = codes[:, 0] | (codes[:, 1] << 2) | (codes[:, 2] << 4) | (codes[:, 3] << 6)
        # one bytes object per window (numpy types a void array's tolist() as a scalar)
        keys = cast(list[bytes], content.view(np.dtype((np.void, content.shape[1]))).ravel().tolist())
        values = np.array(list(map(windows.get, keys, repeat(-1.0))))
        todo = np.flatnonzero(values < 0)
        if len(todo):
            values[todo] = self._trace(origin[todo])
            windows.update(zip([keys[i] for i in todo.tolist()], values[todo].tolist(), strict=True))
        return values

    def disc_share(self, cells: int) -> float:
        """``cells`` as a share of the sensor disc (V's unit)."""
        return cells / self._disc_cells

    def claimed(self) -> npt.NDArray[np.bool_]:
        """A fresh mask of the cells a round's placed robots will see (none yet), for
        :meth:`fresh` and :meth:`claim`: flat over the padded grid."""
        return np.zeros(len(self._codes), dtype=bool)

    def fresh(self, points: Points2D, claimed: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
        """``(M,)`` V of each point counting only the unknown cells not in ``claimed``: what a
        robot there adds to what the robots already placed will see. With nothing claimed it
        is exactly :meth:`__call__`."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        gains = np.zeros(len(points))
        index, origin = self._origins(points)
        self._remember_seen(origin)
        for i, o in zip(index.tolist(), origin.tolist(), strict=True):
            gains[i] = np.count_nonzero(~claimed[self._seen[o]]) / self._disc_cells
        return gains

    def claim(self, point: Points2D, claimed: npt.NDArray[np.bool_]) -> None:
        """Add the unknown cells a scan from ``(2,)`` ``point`` would see to ``claimed``."""
        _, origin = self._origins(np.asarray(point, dtype=np.float64).reshape(-1, 2))
        self._remember_seen(origin)
        for o in origin.tolist():
            claimed[self._seen[o]] = True

    def added(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``(M, K)`` for ``(M, K, 2)`` rows of ``points``: the unknown cells a scan from each
        point sees that no earlier point of its row sees [sensor discs, V's unit].

        It is :meth:`fresh` then :meth:`claim` for each point of a row in turn, from an empty
        claim, in one batch: a cell counts for the first point of the row that sees it.
        """
        rows, per_row = points.shape[:2]
        index, origin = self._origins(points.reshape(-1, 2))
        self._remember_seen(origin)
        seen = [self._seen[o] for o in origin.tolist()]
        lengths = np.array([len(s) for s in seen], dtype=np.intp)
        counts = np.zeros(rows * per_row, dtype=np.int64)
        if lengths.sum() == 0:
            return counts.reshape(rows, per_row) / self._disc_cells
        # one key per (row, cell); np.unique gives each key's first occurrence, which is the
        # earliest point of the row that sees the cell, since the points are in row order
        owner = np.repeat(index, lengths)
        keys = (owner // per_row) * len(self._codes) + np.concatenate(seen)
        _, first = np.unique(keys, return_index=True)
        counts += np.bincount(owner[first], minlength=rows * per_row)
        return counts.reshape(rows, per_row) / self._disc_cells

    def fresh_path(self, path: Points2D, claimed: npt.NDArray[np.bool_]) -> float:
        """What scans along ``path`` (as :meth:`claim_path`) would add to ``claimed`` [sensor discs]."""
        points = _along(np.asarray(path, dtype=np.float64).reshape(-1, 2), SWEEP_STEP * self.sensing_range)
        _, origin = self._origins(points)
        self._remember_seen(origin)
        origin = np.unique(origin)
        if len(origin) == 0:
            return 0.0
        cells = np.unique(np.concatenate([self._seen[o] for o in origin.tolist()]))
        return np.count_nonzero(~claimed[cells]) / self._disc_cells

    def claim_path(self, path: Points2D, claimed: npt.NDArray[np.bool_]) -> None:
        """Add to ``claimed`` what scans along ``(K, 2)`` ``path`` would see: the sensor works in
        transit, so a robot sees the swath its path sweeps, not only the disc where it stops.
        Scans are taken every ``SWEEP_STEP`` sensor radii along the path (and at its end)."""
        points = _along(np.asarray(path, dtype=np.float64).reshape(-1, 2), SWEEP_STEP * self.sensing_range)
        _, origin = self._origins(points)
        self._remember_seen(origin)
        for o in np.unique(origin).tolist():
            claimed[self._seen[o]] = True

    def _origins(self, points: Points2D) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        """``(K,)`` indices of the ``points`` inside the map and ``(K,)`` their padded flat cells."""
        height, width = self._shape
        inside = (points[:, 0] >= 0) & (points[:, 0] < width) & (points[:, 1] >= 0) & (points[:, 1] < height)
        cells = np.floor(points[inside]).astype(np.intp)
        return np.flatnonzero(inside), (cells[:, 1] + self._pad) * self._padded_width + (cells[:, 0] + self._pad)

    def _remember_seen(self, origin: npt.NDArray[np.intp]) -> None:
        """Trace, in one batch, which unknown cells each new cell of ``origin`` sees."""
        missing = np.unique([o for o in origin.tolist() if o not in self._seen]).astype(np.intp)
        if len(missing) == 0:
            return
        per_cell = self._per_cell(missing)  # (window cells, M)
        for column, o in enumerate(missing.tolist()):
            self._seen[o] = o + self._window_offsets[np.flatnonzero(per_cell[:, column])]

    def _trace(self, origin: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
        """``(M,)`` V of the cells at padded flat indices ``origin``, traced now."""
        return np.count_nonzero(self._per_cell(origin), axis=0) / self._disc_cells

    def _per_cell(self, origin: npt.NDArray[np.intp]) -> npt.NDArray[np.float32]:
        """``(window cells, M)`` how many ray samples of each origin see each window cell unknown."""
        codes = self._codes[origin[:, None, None] + self._flat_offsets[None]]  # (M, rays, S)
        # A ray sees everything before its first blocking cell (S if none: a blocked end column).
        blocked = np.ones((*codes.shape[:2], codes.shape[2] + 1), dtype=bool)
        np.equal(codes, _BLOCKED, out=blocked[..., :-1])
        first = blocked.argmax(axis=2)
        seen = (self._steps < first[..., None]) & (codes == _UNKNOWN)
        # Many rays cross the same cell near the origin: count each cell once.
        return self._cell_samples @ seen.reshape(len(origin), -1).T.astype(np.float32)  # (cells, M)


@functools.lru_cache(maxsize=8)
def _crossed(sensing_range: float, padded_width: int) -> npt.NDArray[np.intp]:
    """``(4, C / 4)`` flat offsets of the cells the rays cross, padded to a multiple of 4 (a
    repeat changes no key): a window's key packs their 2-bit codes four to a byte."""
    ray_cells = _ray_cells(sensing_range)
    crossed = np.unique(ray_cells[..., 1] * padded_width + ray_cells[..., 0])
    crossed = np.concatenate([crossed, np.repeat(crossed[:1], -len(crossed) % 4)])
    offsets = np.ascontiguousarray(crossed.reshape(-1, 4).T)
    offsets.flags.writeable = False  # shared by every VisibilityGain through the cache
    return offsets


@functools.lru_cache(maxsize=8)
def _window(sensing_range: float) -> tuple[csr_matrix, float]:
    """``(cells, rays * S)`` one-hot: which cell of the sensor's window each ray sample lies
    in; and how many cells of the window the rays reach (the disc, V's denominator)."""
    reach = int(math.ceil(sensing_range)) + 1
    side = 2 * reach + 1
    ray_cells = _ray_cells(sensing_range)
    window_index = (ray_cells[..., 1] + reach) * side + (ray_cells[..., 0] + reach)
    samples = window_index.size
    one_hot = csr_matrix(
        (np.ones(samples, dtype=np.float32), (window_index.ravel(), np.arange(samples))),
        shape=(side * side, samples),
    )
    return one_hot, float(len(np.unique(window_index)))


@functools.lru_cache(maxsize=8)
def _ray_cells(sensing_range: float) -> npt.NDArray[np.intp]:
    """``(rays, S, 2)`` cell offsets ``(dx, dy)`` each ray from a cell centre crosses.

    Only cells whose centre lies within ``sensing_range`` are kept; a shorter ray is
    padded with its last cell, which changes nothing in the running OR or the count.
    """
    rays = max(8, int(math.ceil(2 * math.pi * sensing_range / RAY_ARC_SPACING)))
    angles = np.arange(rays) * (2 * math.pi / rays)
    distance = np.arange(int(math.ceil(sensing_range / RAY_STEP)) + 1) * RAY_STEP
    direction = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    offsets = np.floor(0.5 + direction[:, None, :] * distance[None, :, None]).astype(np.intp)
    sequences = []
    for ray in offsets:  # once per construction, not on the hot path
        inside = (ray**2).sum(axis=1) <= sensing_range**2
        ray = ray[inside]
        keep = np.ones(len(ray), dtype=bool)
        keep[1:] = np.any(ray[1:] != ray[:-1], axis=1)
        sequences.append(ray[keep])
    length = max(len(s) for s in sequences)
    padded = np.stack([np.concatenate([s, np.repeat(s[-1:], length - len(s), axis=0)]) for s in sequences])
    cells = np.unique(padded, axis=0)
    cells.flags.writeable = False  # shared by every VisibilityGain through the cache
    return cells


def _along(path: Points2D, step: float) -> Points2D:
    """``(K, 2)`` points every ``step`` along the polyline ``path``, its corners and its end included."""
    points = [path[:1]]
    for start, end in zip(path[:-1], path[1:], strict=True):
        length = float(np.linalg.norm(end - start))
        count = max(1, int(math.ceil(length / step)))
        points.append(start + (end - start) * (np.arange(1, count + 1) / count)[:, None])
    return np.concatenate(points)


def metric_gain(
    visibility: npt.NDArray[np.float64], distance: npt.NDArray[np.float64], free_travel: float = 0.0
) -> npt.NDArray[np.float64]:
    """M = V / d (paper section II-B), elementwise.

    ``d`` is the shortest-path length to the point; ``d = 0`` (staying put) is priced as
    ``MIN_TRAVEL``, and an unreachable point (``d = inf``) has M = 0. ``free_travel``: a
    travel the move takes anyway (the pack waits for its slowest robot), priced as that
    travel: ``M = V / max(d, free_travel)`` (0, the paper's price, prices every unit).
    """
    visibility = np.asarray(visibility, dtype=np.float64)
    distance = np.asarray(distance, dtype=np.float64)
    reachable = np.isfinite(distance)
    safe = np.where(reachable, np.maximum(np.maximum(distance, MIN_TRAVEL), free_travel), 1.0)
    return np.where(reachable, visibility / safe, 0.0)
