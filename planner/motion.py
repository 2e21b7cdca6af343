"""Will the pack's synchronous motion keep its links and its separation?

The trajectory stage always has one schedule to fall back on: every robot moves
along its path at a constant speed so that all arrive together ("synchronous";
at normalised time tau each robot has covered the fraction tau of its path). For
straight paths the paper's convexity argument makes that schedule keep every tree
link. Detours around obstacles break the argument, and crossing paths can bring
two robots together. The DFS therefore admits a candidate only if, under this
schedule, the robot stays within the transit range of its parent (and, given a
comm model, stays linked to it under that model) and keeps the minimum separation
from every robot already placed; the trajectory optimiser can then only do better.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.comm import CommModel, DiscModel
from core.polyline import arc_lengths
from core.types import Points2D

TAU_SAMPLES = 64
"""Normalised times at which synchronous motions are compared. Between samples a robot
covers 1/63 of its path (about 0.6 map units on a 35-unit move), which bounds how much
a closer approach between samples can be missed by. A path corner between two samples can
hide a longer parent link (the trajectory stage, which checks the timed motion, then cuts the
move; an exact corner check was tried in the fifth session and not kept, README "Liveness")."""

TAUS = np.linspace(0.0, 1.0, TAU_SAMPLES)

MODEL_GAP = 0.5
"""Largest step of either robot between two instants at which a comm model that is not
convex in the positions (line of sight, path loss) is asked about a link [map units].
The samples are refined linearly to this gap; every segment between two refined instants
lies within ``MODEL_GAP / 2`` of one that was asked (the endpoints move linearly), well
inside ``core.radio.TOLERANCE``. The disc needs no refinement: a distance is convex
between samples, so it is largest at one."""


def refined(*motions: Points2D) -> list[Points2D]:
    """The ``(S, 2)`` sample sequences ``motions`` (one per robot, equal S), refined by linear
    interpolation until no robot moves more than ``MODEL_GAP`` between samples."""
    steps = max((float(np.linalg.norm(np.diff(m, axis=0), axis=1).max(initial=0.0)) for m in motions), default=0.0)
    factor = int(np.ceil(steps / MODEL_GAP))
    if factor <= 1:
        return list(motions)
    count = len(motions[0])
    coarse = np.arange(count, dtype=np.float64)
    fine = np.linspace(0.0, count - 1.0, (count - 1) * factor + 1)
    return [np.column_stack([np.interp(fine, coarse, m[:, 0]), np.interp(fine, coarse, m[:, 1])]) for m in motions]


def links_hold(paths: list[Points2D], edges: npt.NDArray[np.int64], model: CommModel) -> bool:
    """True if every link of ``(E, 2)`` ``edges`` holds under ``model`` at every refined instant
    of the synchronous schedule along ``paths`` (one per robot): the check of the convoy's,
    the gather's and the retreat's moves under a model stricter than the distance bound."""
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if model.convex or len(edges) == 0:
        return True
    samples = refined(*(synchronous_samples(p) for p in paths))
    stacked = np.stack(samples)  # (N, S, 2)
    return bool(model.linked(stacked[edges[:, 0]].reshape(-1, 2), stacked[edges[:, 1]].reshape(-1, 2)).all())


def synchronous_samples(path: Points2D) -> Points2D:
    """``(TAU_SAMPLES, 2)`` positions along ``path`` at evenly spaced arc-length fractions."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) == 1:
        return np.repeat(path, TAU_SAMPLES, axis=0)
    cumulative = arc_lengths(path)
    if cumulative[-1] <= 0.0:
        return np.repeat(path[:1], TAU_SAMPLES, axis=0)
    arc = TAUS * cumulative[-1]
    return np.column_stack([np.interp(arc, cumulative, path[:, 0]), np.interp(arc, cumulative, path[:, 1])])


def motion_admissible(
    motion: Points2D,
    parent: Points2D | None,
    others: list[Points2D],
    transit_range: float,
    min_separation: float,
    model: CommModel | None = None,
) -> bool:
    """True if ``motion`` (samples of one robot) keeps its link to ``parent`` and its separation.

    Args:
        motion: ``(S, 2)`` the robot's synchronous samples.
        parent: ``(S, 2)`` its tree parent's, or None for the root.
        others: ``(S, 2)`` samples of every robot already placed (the parent included).
        transit_range: the longest the parent link may get (trajopt's smooth bound), or its
            length at the start if that is longer [map units].
        min_separation: the least distance to any placed robot, or their distance at the
            start if that is smaller [map units].
        model: when given, the parent link must also hold under the comm model at every
            sample, if it holds at the start (the disc's holds whenever the distance bound
            does: ``transit_range < R_c``).
    """
    if parent is not None:
        link = np.linalg.norm(motion - parent, axis=1)
        # A link that already starts longer (tracking error) may not grow, but may stay.
        if link.max() > max(transit_range, link[0]) + 1e-9:
            return False
        if model is not None:
            near, far = (motion, parent) if model.convex else refined(motion, parent)
            linked = model.linked(near, far)
            if linked[0] and not linked.all():
                return False
    if others:
        gaps = np.linalg.norm(np.stack(others) - motion[None], axis=2)  # (J, S)
        # Likewise two robots that already stand closer than the minimum separation may not close in.
        if np.any(gaps.min(axis=1) < np.minimum(min_separation, gaps[:, 0]) - 1e-9):
            return False
    return True


def synchronous_samples_of(paths: list[Points2D]) -> npt.NDArray[np.float64]:
    """``(M, TAU_SAMPLES, 2)``: :func:`synchronous_samples` of each path, bit for bit, in one pass.

    Each path is padded to the longest by repeating its end, which adds zero-length
    segments past its arc length: they change no cumulative length, and a sample at the
    full length lands on the end either way. The interpolation does ``np.interp``'s float
    operations (its segment is the last vertex at or before the arc, a sample on a vertex
    takes the vertex, else ``slope * (arc - start) + value``). The work is done in x and y
    planes with flat ``take`` gathers, and the vertex count reduces over the first axis:
    numpy is slow on a short last axis.
    """
    count = len(paths)
    if count == 0:
        return np.empty((0, TAU_SAMPLES, 2))
    rows = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in paths]
    sizes = np.fromiter(map(len, rows), np.intp, count)
    longest = int(sizes.max())
    # every path's vertices, then its end repeated, in one gather (copies: the same bits)
    first = np.cumsum(sizes) - sizes
    padded = np.concatenate(rows)[first[:, None] + np.minimum(np.arange(longest), sizes[:, None] - 1)]
    if longest == 1:
        return np.repeat(padded, TAU_SAMPLES, axis=1)
    xs, ys = np.ascontiguousarray(padded[..., 0]), np.ascontiguousarray(padded[..., 1])  # (M, L)
    cumulative = np.zeros((count, longest))
    dx, dy = xs[:, 1:] - xs[:, :-1], ys[:, 1:] - ys[:, :-1]  # np.diff's subtraction
    cumulative[:, 1:] = np.cumsum(np.sqrt(dx * dx + dy * dy), axis=1)
    total = cumulative[:, -1]
    arc = TAUS[None, :] * total[:, None]  # (M, S)
    # the segment of each sample: the last vertex whose cumulative length is <= the arc
    vertex = np.count_nonzero(cumulative.T[:, :, None] <= arc[None], axis=0) - 1  # (M, S)
    segment = np.minimum(vertex, longest - 2)  # a sample past the last vertex's start is on it
    base = np.arange(count)[:, None] * longest
    # flat positions; % longest keeps fancy indexing's wrap of a -1 (only for a non-finite path)
    at_segment, at_next, at_vertex = base + segment % longest, base + segment + 1, base + vertex % longest
    flat_cumulative = cumulative.reshape(-1)
    low, high = flat_cumulative.take(at_segment), flat_cumulative.take(at_next)
    span, along = high - low, arc - low
    on_vertex = flat_cumulative.take(at_vertex) == arc  # a sample on a vertex takes it, as np.interp does
    planes = []
    for plane in (xs.reshape(-1), ys.reshape(-1)):
        start = plane.take(at_segment)
        with np.errstate(invalid="ignore", divide="ignore"):
            value = (plane.take(at_next) - start) / span * along + start
        planes.append(np.where(on_vertex, plane.take(at_vertex), value))
    samples = np.stack(planes, axis=-1)
    still = total <= 0.0
    samples[still] = padded[still, :1]
    return samples


def clear_of_standing(paths: list[Points2D], standing: Points2D, spacing: float) -> npt.NDArray[np.bool_]:
    """``(M,)`` True where a path never comes closer to any of ``(J, 2)`` robots that stand than
    ``spacing``, or than it starts if that is less; exact (point to polyline), not sampled.

    A robot that stands is passed at every point of a path whatever the timing, so a path that
    comes closer to it than that admits no timing the trajectory stage would accept: the stage
    keeps every two robots ``min(spacing, as far as they start)`` apart, and cuts the motion at
    the first instant it would not, found in closed form. For a pair that starts within the
    spacing that is the first instant the gap shrinks at all; the 64 samples can miss such a
    dip, and the stage then carries out nothing (issue #11, the sixth session's diagnosis).
    """
    standing = np.asarray(standing, dtype=np.float64).reshape(-1, 2)
    ok = np.ones(len(paths), dtype=bool)
    if len(standing) == 0:
        return ok
    for index, path in enumerate(paths):
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        start_gap = np.linalg.norm(standing - path[0], axis=1)  # (J,)
        if len(path) == 1:
            continue
        a, b = path[:-1], path[1:]  # (K, 2) segments
        along = b - a
        squared = np.sum(along * along, axis=1)
        offset = standing[:, None, :] - a[None]  # (J, K, 2)
        fraction = np.clip(np.sum(offset * along[None], axis=2) / np.where(squared > 0.0, squared, 1.0), 0.0, 1.0)
        nearest = a[None] + fraction[..., None] * along[None]
        closest = np.linalg.norm(standing[:, None, :] - nearest, axis=2).min(axis=1)  # (J,)
        ok[index] = bool(np.all(closest >= np.minimum(spacing, start_gap) - 1e-9))
    return ok


def exact_spacing(
    positions: Points2D,
    placed: dict[int, Points2D],
    robot: int,
    paths: list[Points2D],
    waiting: Sequence[int],
    spacing: float,
) -> npt.NDArray[np.bool_]:
    """``(M,)`` :func:`clear_of_standing` between ``robot`` (each of its candidate ``paths``) and
    every robot that stands within ``spacing`` of it now: ``placed`` (robot -> path) and staying,
    or ``waiting`` (it may have to stay), when the candidate moves; placed and moving, when the
    candidate is a stay (a one-point path). ``[planner] exact_spacing`` (issue #11).

    Two robots already that close may not close in at all, and the trajectory stage finds the
    first instant they would in closed form: a dip the 64 samples miss, or a draw-in that leaves
    such a robot standing in another's way, leaves it no motion to carry out, and the planner,
    on the same map from the same place, plans the same move again (README, "Liveness").
    """
    here = np.asarray(positions, dtype=np.float64)
    near = [j for j in [*placed, *waiting] if j != robot and np.linalg.norm(here[j] - here[robot]) < spacing]
    ok = np.ones(len(paths), dtype=bool)
    if not near:
        return ok
    standing = [j for j in near if j not in placed or len(placed[j]) == 1]
    moving = [placed[j] for j in near if j in placed and len(placed[j]) > 1]
    ok &= clear_of_standing(paths, here[standing], spacing)
    if moving:
        clear = bool(clear_of_standing(moving, here[robot][None], spacing).all())
        ok &= np.array([clear or len(path) > 1 for path in paths], dtype=bool)
    return ok


def admissible_motions(
    motions: npt.NDArray[np.float64],
    parent: Points2D | None,
    others: list[Points2D],
    transit_range: float,
    min_separation: float,
    model: CommModel | None = None,
) -> npt.NDArray[np.bool_]:
    """``(M,)`` :func:`motion_admissible` for each of ``(M, S, 2)`` motions, in a few numpy passes.

    The same float operations and comparisons as the one-motion test (which stays its
    reference; a test compares the two on random inputs).
    """
    motions = np.asarray(motions, dtype=np.float64)
    ok = np.ones(len(motions), dtype=bool)
    if len(motions) == 0:
        return ok
    # x and y apart: a norm over a last axis of two is slow; sqrt(dx * dx + dy * dy) is its float operations
    motion_x, motion_y = motions[..., 0], motions[..., 1]
    if parent is not None:
        dx, dy = motion_x - parent[:, 0], motion_y - parent[:, 1]
        link = np.sqrt(dx * dx + dy * dy)  # (M, S)
        start = link[:, 0]
        # Python's max(transit_range, start): the start only when it is larger
        bound = np.where(start > transit_range, start, transit_range)
        ok &= ~(link.max(axis=1) > bound + 1e-9)
        if model is not None:
            count, samples = link.shape
            if type(model) is DiscModel:  # its linked() is norm(motion - parent) <= R_c: these very lengths
                linked = link <= model.comm_range
            else:
                linked = model.linked(motions.reshape(-1, 2), np.tile(parent, (count, 1))).reshape(count, samples)
            ok &= ~(linked[:, 0] & ~linked.all(axis=1))
    if others:
        placed = np.stack(others)  # (J, S, 2)
        dx = placed[None, :, :, 0] - motion_x[:, None]
        dy = placed[None, :, :, 1] - motion_y[:, None]
        squared = dx * dx + dy * dy  # (M, J, S)
        # sqrt is monotone and correctly rounded: the sqrt of the least square is the least gap
        closest, first = np.sqrt(squared.min(axis=2)), np.sqrt(squared[:, :, 0])
        ok &= ~np.any(closest < np.minimum(min_separation, first) - 1e-9, axis=1)
    return ok


def _knots(path: Points2D) -> tuple[npt.NDArray[np.float64], Points2D]:
    """The synchronous schedule of ``path`` as ``(fractions, vertices)``: at normalised time
    ``fractions[k]`` the robot is at ``vertices[k]``, and it moves linearly in between."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    cumulative = arc_lengths(path)
    if len(path) == 1 or cumulative[-1] <= 0.0:
        return np.array([0.0, 1.0]), np.repeat(path[:1], 2, axis=0)
    return cumulative / cumulative[-1], path


def offsets(first: Points2D, second: Points2D, taus: npt.NDArray[np.float64] | None = None) -> Points2D:
    """``(T, 2)`` the first robot's position less the second's on the synchronous schedule along
    ``first`` and ``second``, at normalised times ``taus`` (default: the union of both paths' knots,
    between which the offset is linear)."""
    fa, va = _knots(first)
    fb, vb = _knots(second)
    taus = np.union1d(fa, fb) if taus is None else taus
    a = np.column_stack([np.interp(taus, fa, va[:, 0]), np.interp(taus, fa, va[:, 1])])
    b = np.column_stack([np.interp(taus, fb, vb[:, 0]), np.interp(taus, fb, vb[:, 1])])
    return a - b


def closest_approach(first: Points2D, second: Points2D) -> float:
    """The least distance between two robots moving on the synchronous schedule along the
    paths ``first`` and ``second``, exact (not sampled) [map units].

    On the union of both paths' knots each robot moves linearly, so their offset is linear in
    time on each interval and its least norm there has a closed form: the trajectory stage's
    own way of finding the first instant two robots come too close (``trajopt/fallback.py``).
    """
    offset = offsets(first, second)
    start, along = offset[:-1], np.diff(offset, axis=0)
    squared = np.sum(along * along, axis=1)
    t = np.clip(-np.sum(start * along, axis=1) / np.where(squared > 0.0, squared, 1.0), 0.0, 1.0)
    return float(np.linalg.norm(start + t[:, None] * along, axis=1).min(initial=np.linalg.norm(offset[-1])))


def longest_gap(first: Points2D, second: Points2D) -> float:
    """The greatest distance between two robots moving on the synchronous schedule along the
    paths ``first`` and ``second``, exact (not sampled) [map units].

    On the union of both paths' knots their offset is linear in time, and the norm of a linear
    function is convex, so on each interval it peaks at an end: the greatest of the gaps at the
    knots is the greatest at any instant. Why exact: a link that stands a hair under the transit
    range and grows for a moment at the start, while the robots turn onto their paths, passes a
    test at the synchronous samples (2 to 3 units apart on a long path) and the trajectory stage
    cuts the move at the first instant the link passes the range (``trajopt/fallback.py``), before
    anyone has moved (issue #11, the eighth session: dense 5200's walk back, held 3 times in a row
    whenever the fallback took over, so it handed back to a loop that cycled).
    """
    return float(np.linalg.norm(offsets(first, second), axis=1).max())


def spacing_kept(first: Points2D, second: Points2D, min_separation: float) -> bool:
    """Whether two synchronous motions keep ``min(min_separation, their start gap)`` apart at
    every instant, exactly: the rule :func:`motion_admissible` tests at the samples only.

    Why exact: a pair that stands at or a hair inside the spacing (a prefix the trajectory
    stage cut there, tracking error) may not close in at all, and the stage cuts the motion at
    the first instant it would. On a long path the samples lie several map units apart, so a
    dip right after the start passes the sampled test and the stage carries out nothing; on
    the same map from the same place the planner plans the same move again, every iteration
    (issue #11, the seventh session: maze 6154 wedged at 0.790 from iteration 81).
    """
    start_gap = float(np.linalg.norm(np.asarray(first, dtype=np.float64).reshape(-1, 2)[0]
                                     - np.asarray(second, dtype=np.float64).reshape(-1, 2)[0]))  # fmt: skip
    return closest_approach(first, second) >= min(min_separation, start_gap) - 1e-9


def near_misses(
    motions: npt.NDArray[np.float64],
    others: npt.NDArray[np.float64],
    lengths: npt.NDArray[np.float64],
    other_lengths: npt.NDArray[np.float64],
    min_separation: float,
) -> npt.NDArray[np.bool_]:
    """``(M, J)`` True where the samples of ``(M, S, 2)`` ``motions`` and ``(J, S, 2)`` ``others``
    leave room for a dip below the spacing between two samples: their least sampled gap is
    within the two robots' travel between samples of ``min(min_separation, start gap)``.
    Only these pairs need :func:`spacing_kept`; every other pair keeps the spacing at every instant
    (between two samples each robot moves at most its path length / (TAU_SAMPLES - 1))."""
    # x and y apart, squares before the root (numpy is slow on a last axis of two; sqrt is monotone)
    dx = others[None, :, :, 0] - motions[:, None, :, 0]
    dy = others[None, :, :, 1] - motions[:, None, :, 1]
    squared = dx * dx + dy * dy  # (M, J, S)
    slack = (lengths[:, None] + other_lengths[None]) / (TAU_SAMPLES - 1)
    return np.sqrt(squared.min(axis=2)) < np.minimum(min_separation, np.sqrt(squared[:, :, 0])) + slack


def spaced_exactly(
    paths: list[Points2D],
    motions: npt.NDArray[np.float64],
    placed_paths: list[Points2D],
    placed_motions: list[Points2D],
    ok: npt.NDArray[np.bool_],
    min_separation: float,
) -> npt.NDArray[np.bool_]:
    """``(M,)`` False where one of ``paths`` (with its ``(M, S, 2)`` samples ``motions``; the ``ok``
    ones only) dips below the spacing from one of ``placed_paths`` between two samples:
    :func:`spacing_kept` on the pairs :func:`near_misses` leaves (the DFS admission's exact part)."""
    kept = np.ones(len(paths), dtype=bool)
    candidates = np.flatnonzero(ok)
    lengths = np.array([_length(paths[i]) for i in candidates])
    near = near_misses(motions[candidates], np.stack(placed_motions), lengths,
                       np.array([_length(p) for p in placed_paths]), min_separation)  # fmt: skip
    for row, column in zip(*np.nonzero(near), strict=True):
        index = int(candidates[row])
        if kept[index]:
            kept[index] = spacing_kept(paths[index], placed_paths[column], min_separation)
    return kept


def _length(path: Points2D) -> float:
    """The arc length of ``path`` [map units]."""
    vertices = np.asarray(path, dtype=np.float64).reshape(-1, 2).tolist()
    return sum(math.dist(a, b) for a, b in zip(vertices[:-1], vertices[1:], strict=True))  # a few vertices: no numpy
