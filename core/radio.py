"""Segments against obstacles: the geometry behind the wall-aware comm models.

Two sides, as everywhere in the pack (truth and belief stay apart):

- :class:`ObstacleCrossings` measures, for straight segments ``p -> q``, how they pass
  through *given* polygons: how many pieces of each segment lie inside them (the walls
  ``w`` of the path-loss model) and their total length (the thickness variant). The
  ground truth builds it on the world's obstacles (``core.comm``'s line-of-sight and
  path-loss models); it runs at every physics step, so it is vectorised: one STRtree
  query for all segments, then ``shapely.intersection`` only for the pairs that meet.
- :class:`KnownClearance` answers on a belief grid whether a segment runs through
  space the pack *knows* to be clear: the planner's side (``planner.spec.PackSpec``).

**Why a link the planner calls clear cannot be cut by an unseen wall.** A cell is FREE
in the belief only when a lidar sample landed in it before the ray's hit, so a FREE cell
holds free space but may straddle an obstacle's outline; every cell a ray stopped in is
OCCUPIED, and a cell entirely inside an obstacle is never FREE (no sample lands there).
*Assumption:* every obstacle is at least 2 map units (cells) thick, or aligned to the
grid (raster maps): then every obstacle point lies in a non-FREE cell or in a FREE cell
with a non-FREE 8-neighbour (tested on random worlds in ``tests/core/test_radio.py``).
:class:`KnownClearance` calls a cell *clear* when every cell within ``MARGIN_CELLS`` = 2
(Chebyshev) of it is FREE, and a segment clear when every sample along it, ``STEP`` =
0.25 apart, lies in a clear cell. Take any point ``y`` within Chebyshev distance
``1 - STEP / 2`` of the checked segment: it is within 1 of a sample in a clear cell
``c``, so ``y``'s cell is one of ``c``'s 8-neighbours (or ``c``), and all of *its*
8-neighbours are FREE; by the assumption ``y`` is not inside an obstacle. So the
segment, and every segment within ``TOLERANCE`` = 0.875 of it (the real positions,
off their trajectory by at most the tracking error, and the instants between two
checked samples), crosses no obstacle, known or not: unknown space counts as wall.
The first and last ``END_SKIP`` = 1 map unit of a link are not checked: they lie inside
the robots' own bodies (radius >= ``END_SKIP`` + the tracking error), which are clear.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from scipy.ndimage import minimum_filter

from core.types import Mask, Points2D

Floats = npt.NDArray[np.float64]
"""``(M,)`` one number per pair."""

Booleans = npt.NDArray[np.bool_]
"""``(M,)`` one flag per pair."""

MARGIN_CELLS = 2
"""Chebyshev radius of FREE cells a clear cell needs around it [cells] (module docstring)."""

STEP = 0.25
"""Spacing of the samples along a segment checked on the belief [map units]."""

TOLERANCE = 1.0 - STEP / 2
"""How far a segment may move from a checked clear one and stay clear [map units]."""

END_SKIP = 1.0
"""Length at each end of a link left unchecked: inside the robots' bodies [map units]."""


@dataclass(frozen=True)
class RadioParams:
    """The path-loss models' parameters (``[comm]`` keys of the same names).

    Attributes:
        exponent: n, the path-loss exponent (2 in free space, 2.5 a typical indoor value).
        wall_loss_db: WAF, the loss per wall the link passes through [dB].
        thickness_loss_db: the thickness variant's loss per map unit inside obstacles [dB / map unit].
        threshold_db: the least signal a link needs, relative to P_ref = 0 dB, the free-space
            signal at R_c [dB]; below 0 lengthens the range.
    """

    exponent: float = 2.5
    wall_loss_db: float = 20.0
    thickness_loss_db: float = 10.0
    threshold_db: float = 0.0


BLOCKED = 1.0
"""A blocked link's cost is its length plus ``BLOCKED * R_c``: beyond R_c, so unlinked [map units / R_c]."""


def sight_costs(distance: Floats, comm_range: float, blocked_within: Callable[[Booleans], Booleans]) -> Floats:
    """Distances, raised by ``BLOCKED * R_c`` where a pair within R_c is blocked (only those are tested)."""
    near = distance <= comm_range
    costs = np.array(distance, dtype=np.float64)
    if near.any():
        costs[near] += BLOCKED * comm_range * blocked_within(near)
    return costs


def as_pairs(first: Points2D, second: Points2D) -> tuple[Points2D, Points2D, Floats]:
    """``(M, 2)`` float copies of both ends and ``(M,)`` their distances [map units]."""
    first = np.asarray(first, dtype=np.float64).reshape(-1, 2)
    second = np.asarray(second, dtype=np.float64).reshape(-1, 2)
    return first, second, np.linalg.norm(first - second, axis=-1)




class ObstacleCrossings:
    """How straight segments pass through a set of polygons (the true obstacles).

    Args:
        obstacles: the obstacles (any shapely geometry; its polygons are used), or None.
    """

    def __init__(self, obstacles: shapely.Geometry | None) -> None:
        parts = np.zeros(0, dtype=object) if obstacles is None else shapely.get_parts(obstacles)
        self.pieces = np.asarray([p for p in parts if isinstance(p, shapely.Polygon) and not p.is_empty], dtype=object)
        self.tree = shapely.STRtree(self.pieces)

    def through(self, first: Points2D, second: Points2D) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """``(M,)`` pieces of each segment ``first[k] -> second[k]`` of positive length inside the
        obstacles, and ``(M,)`` their total length [map units]."""
        first = np.asarray(first, dtype=np.float64).reshape(-1, 2)
        second = np.asarray(second, dtype=np.float64).reshape(-1, 2)
        counts, lengths = np.zeros(len(first), dtype=np.int64), np.zeros(len(first))
        if len(first) == 0 or len(self.pieces) == 0:
            return counts, lengths
        segments = np.asarray(shapely.linestrings(np.stack([first, second], axis=1)), dtype=object)
        segment, piece = self.tree.query(segments, predicate="intersects")
        if len(segment) == 0:
            return counts, lengths
        parts, owner = shapely.get_parts(shapely.intersection(segments[segment], self.pieces[piece]), return_index=True)
        part_lengths = shapely.length(parts)
        inside = part_lengths > 0.0  # a touched corner or a point is no crossing
        np.add.at(counts, segment[owner[inside]], 1)
        np.add.at(lengths, segment[owner[inside]], part_lengths[inside])
        return counts, lengths


class KnownClearance:
    """Whether segments run only through space the belief knows to be clear (module docstring).

    Args:
        free: ``(H, W)`` True where the belief's cell is FREE.
    """

    def __init__(self, free: Mask) -> None:
        size = 2 * MARGIN_CELLS + 1
        self.clear: Mask = minimum_filter(np.asarray(free, dtype=np.uint8), size=size, mode="constant", cval=0) > 0
        # a border of blocked cells round the map: a sample outside it lands there after clipping
        self._padded = np.pad(self.clear, 1, constant_values=False).ravel()
        self._width = self.clear.shape[1] + 2
        self._limits = (float(self.clear.shape[1] + 1), float(self.clear.shape[0] + 1))

    def blocked(self, first: Points2D, second: Points2D) -> npt.NDArray[np.bool_]:
        """``(M,)`` True where the segment ``first[k] -> second[k]`` is not known to be clear."""
        first = np.asarray(first, dtype=np.float64).reshape(-1, 2)
        second = np.asarray(second, dtype=np.float64).reshape(-1, 2)
        along = second - first
        length = np.sqrt(along[:, 0] * along[:, 0] + along[:, 1] * along[:, 1])
        checked = length > 2 * END_SKIP
        blocked = np.zeros(len(first), dtype=bool)
        if not checked.any():
            return blocked
        start, along, length = first[checked], along[checked], length[checked]
        # samples at END_SKIP, END_SKIP + STEP, ... and exactly at length - END_SKIP, per segment
        count = int(np.ceil((length.max() - 2 * END_SKIP) / STEP)) + 1
        arcs = np.minimum(END_SKIP + STEP * np.arange(count)[None, :], (length - END_SKIP)[:, None])  # (M, S)
        arcs /= length[:, None]
        # cell (row, col) of the map is (row + 1, col + 1) of the padded grid
        x = np.clip(start[:, :1] + 1.0 + arcs * along[:, :1], 0.0, self._limits[0])
        y = np.clip(start[:, 1:] + 1.0 + arcs * along[:, 1:], 0.0, self._limits[1])
        flat = y.astype(np.intp) * self._width + x.astype(np.intp)
        blocked[checked] = ~self._padded[flat].all(axis=1)
        return blocked
