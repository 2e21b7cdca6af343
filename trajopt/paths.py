"""Path geometry for the NLPs: arc length, knot grids, the synchronous schedule.

A robot's progress along its polyline is its arc length s [map units]. The NLPs use
M common knot intervals; each robot is assigned one path segment per interval, so
that its straight motion between two knots stays on its own polyline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.polyline import arc_lengths
from core.types import Points2D
from trajopt.types import Trajectory

_SAME_POINT = 1e-12
"""Consecutive vertices closer than this [map units] are one vertex."""


def clean_polyline(path: Points2D) -> Points2D:
    """``(K', 2)`` copy of ``path`` without zero-length segments."""
    points = np.asarray(path, dtype=float).reshape(-1, 2)
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(points, axis=0), axis=1) > _SAME_POINT
    return points[keep]


def segment_count(path: Points2D) -> int:
    """Number of non-degenerate segments of ``path``."""
    return len(clean_polyline(path)) - 1


@dataclass(frozen=True)
class KnotGrid:
    """Each robot's segment per knot interval, as NLP parameters and bounds.

    At knot k robot i is at ``offset[i, k] + progress * direction[i, k]``, with
    progress (arc length) in ``[lower[i, k], upper[i, k]]``. Where the robot changes
    segment the bounds coincide: the knot sits on the shared vertex.

    Attributes:
        offset, direction: ``(N, M + 1, 2)`` line of the segment used at each knot.
        lower, upper: ``(N, M + 1)`` progress bounds [map units].
        guess: ``(N, M + 1)`` progress of a cold start, inside the bounds.
    """

    offset: npt.NDArray[np.float64]
    direction: npt.NDArray[np.float64]
    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    guess: npt.NDArray[np.float64]

    @property
    def intervals(self) -> int:
        """M, the number of knot intervals."""
        return int(self.lower.shape[1] - 1)

    def points(self, progress: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``(M + 1, N, 2)`` knot positions for ``(N, M + 1)`` progress values."""
        return np.swapaxes(self.offset + progress[..., None] * self.direction, 0, 1)


ASSIGNMENTS = ("index", "arc")
"""How corners go to knots: "index" puts every robot's j-th corner at the same knot
(a pack that detours together turns together); "arc" orders corners as the
synchronous schedule meets them (by arc-length fraction)."""


def corner_knots(lengths: npt.NDArray[np.float64], intervals: int, assignment: str = "index") -> npt.NDArray[np.int64]:
    """Knot index of every vertex of one path, ``(n + 1,)`` for n segments.

    Vertices go to the knot nearest their fraction (j / n for "index", arc length
    for "arc"), kept strictly increasing so that every segment gets at least one
    interval. Needs ``intervals >= n``.
    """
    count = len(lengths)
    if assignment == "arc":
        fraction = np.cumsum(lengths)[:-1] / np.sum(lengths)
    else:
        fraction = np.arange(1, count) / count
    knots = np.rint(fraction * intervals).astype(np.int64)
    for j in range(count - 1):  # at most a few corners per path
        knots[j] = max(knots[j], knots[j - 1] + 1 if j > 0 else 1)
    for j in range(count - 2, -1, -1):
        knots[j] = min(knots[j], knots[j + 1] - 1 if j < count - 2 else intervals - 1)
    return np.concatenate([[0], knots, [intervals]])


def knot_grid(paths: list[Points2D], intervals: int, assignment: str = "index") -> KnotGrid:
    """Assign every robot's segments to ``intervals`` common knot intervals (see ASSIGNMENTS)."""
    robots = len(paths)
    shape = (robots, intervals + 1)
    offset, direction = np.zeros(shape + (2,)), np.zeros(shape + (2,))
    lower, upper, guess = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    knot = np.arange(intervals + 1)
    for robot, raw in enumerate(paths):  # per robot, not per cell: N is small
        path = clean_polyline(raw)
        if len(path) == 1:
            offset[robot] = path[0]
            continue
        lengths = np.linalg.norm(np.diff(path, axis=0), axis=1)
        cumulative = arc_lengths(path)
        vertex_knot = corner_knots(lengths, intervals, assignment)
        segment = np.clip(np.searchsorted(vertex_knot, knot, side="right") - 1, 0, len(lengths) - 1)
        unit = (path[1:] - path[:-1]) / lengths[:, None]
        direction[robot] = unit[segment]
        offset[robot] = path[segment] - cumulative[segment, None] * unit[segment]
        lower[robot] = cumulative[segment]
        upper[robot] = cumulative[segment + 1]
        lower[robot, vertex_knot] = upper[robot, vertex_knot] = cumulative
        guess[robot] = np.interp(knot, vertex_knot, cumulative)
    return KnotGrid(offset, direction, lower, upper, guess)


KNOT_MERGE = 1e-7
"""Knot times closer than this are merged [s]. Two robots whose corners fall at nearly the same
fraction of their paths (a walk back of a synchronous move: its corners are the move's common
knots) give knots 1e-15 s apart, over which the positions differ by their rounding (1e-14 units),
a speed of twice the limit to ``check_trajectory``, which then refuses the whole schedule and the
pack halts: each time the same plan (issue #11, the eighth session: dense 5200 held from
iteration 162 to 300). Dropping a corner this near a knot moves that robot's trajectory off its
path by at most ``max_speed * KNOT_MERGE`` (1e-6 units at 10 units/s), and the check still tests
the trajectory as built."""


def synchronous_trajectory(paths: list[Points2D], max_speed: float) -> Trajectory:
    """Every robot at constant speed along its path, all arriving at once.

    The slowest robot drives at max_speed. Knots are the union of all robots' corner
    times, so between knots every robot moves in a straight line.
    """
    clean = [clean_polyline(path) for path in paths]
    cumulative = [arc_lengths(path) for path in clean]
    lengths = np.array([c[-1] for c in cumulative])
    duration = float(lengths.max()) / max_speed if len(lengths) else 0.0
    if duration <= 0.0:
        return Trajectory(np.zeros(1), np.stack([path[0] for path in clean])[None])
    corners = [c[1:-1] / c[-1] * duration for c in cumulative if c[-1] > 0.0]
    times = np.unique(np.concatenate([[0.0, duration], *corners]))
    # knots a float's noise apart are one knot (KNOT_MERGE): the end stays, a corner so near it goes
    keep = np.concatenate([np.diff(times) >= KNOT_MERGE, [True]])
    keep[0] = True
    times = times[keep]
    positions = np.empty((len(times), len(clean), 2))
    for robot, (path, cum) in enumerate(zip(clean, cumulative, strict=True)):
        progress = times / duration * cum[-1]
        positions[:, robot, 0] = np.interp(progress, cum, path[:, 0])
        positions[:, robot, 1] = np.interp(progress, cum, path[:, 1])
    return Trajectory(times, positions)


def _point_segment_distance(
    point: npt.NDArray[np.float64], start: npt.NDArray[np.float64], end: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Distance from ``(..., 2)`` points to ``(..., 2)`` segments, broadcast."""
    along = end - start
    squared = np.sum(along * along, axis=-1)
    fraction = np.clip(np.sum((point - start) * along, axis=-1) / np.where(squared > 0, squared, 1.0), 0.0, 1.0)
    return np.linalg.norm(point - start - fraction[..., None] * along, axis=-1)


def _cross(
    o: npt.NDArray[np.float64], a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def path_distances(paths: list[Points2D]) -> npt.NDArray[np.float64]:
    """``(N, N)`` smallest distance between every two robots' polylines [map units]."""
    clean = [clean_polyline(path) for path in paths]
    # A robot that stays put is one degenerate segment.
    segments = [np.stack([p[:-1], p[1:]], axis=1) if len(p) > 1 else np.stack([p, p], axis=1) for p in clean]
    owner = np.concatenate([np.full(len(s), robot) for robot, s in enumerate(segments)])
    both = np.concatenate(segments)
    a0, a1 = both[:, None, 0], both[:, None, 1]
    b0, b1 = both[None, :, 0], both[None, :, 1]
    distance = np.minimum.reduce([
        _point_segment_distance(a0, b0, b1),
        _point_segment_distance(a1, b0, b1),
        _point_segment_distance(b0, a0, a1),
        _point_segment_distance(b1, a0, a1),
    ])
    crossing = (_cross(a0, a1, b0) * _cross(a0, a1, b1) < 0) & (_cross(b0, b1, a0) * _cross(b0, b1, a1) < 0)
    distance = np.where(crossing, 0.0, distance)
    result = np.full((len(paths), len(paths)), np.inf)
    np.minimum.at(result, (owner[:, None], owner[None, :]), distance)
    return result


def close_pairs(paths: list[Points2D], min_separation: float) -> list[tuple[int, int]]:
    """Robot pairs ``i < j`` whose paths come closer than ``min_separation``.

    Only these pairs can ever violate the separation, whatever the timing.
    """
    if min_separation <= 0.0 or len(paths) < 2:
        return []
    distance = path_distances(paths)
    first, second = np.nonzero(np.triu(distance < min_separation * (1.0 + 1e-9), k=1))
    return [(int(i), int(j)) for i, j in zip(first, second, strict=True)]
