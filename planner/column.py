"""The column: how the pack follows a base that drives away faster than it can explore (issue #16).

A moving base is a known plan: its road ahead is a polyline it drives at a known speed,
clear of obstacles. When no exploring move keeps the link to it (the trajectory stage
can only cut the move short), the pack strings itself behind the base on that road.

**Column** (``build_column``). The base is the head; its trail is ``road``, the route it
drives from where it stands now. The robots join as in the convoy (``planner/convoy.py``,
``build_chain``): a robot is strung behind the base or a robot already strung when its
shortest known path to it is at most ``transit_range``, so robot ``k`` gets

    trail_k = path(k -> parent_k) + trail_{parent_k},    trail_base = road,

and every trail ends on the base's road. If no chain holds every robot, a tree does
(each robot behind the nearest strung vertex it reaches within the range, Prim's order):
the argument below needs each trail to end in its parent's, not a chain.

**Move** (``column_positions``). The base drives ``speed * t`` along ``road`` in the first
``t`` seconds; every robot advances the same arc length ``speed * t`` along its own trail.

**Guarantee (safety).** At every instant a robot and its parent stand on the robot's
trail at arc distance ``gap_k = |path(k -> parent_k)|`` (both advanced the same arc; for
a robot behind the base, the base is on ``road``, the tail of the robot's trail), and the
straight distance between two points of a polyline is at most the arc between them, so
every link of the column is at most ``gap_k <= transit_range`` throughout: the column's
tree spans the working robots and the base, so the network is connected at every
instant. Each robot moves at the base's speed, which is below ``0.9 * max_speed`` (the
scenario check), so it can keep to its schedule. Every path is a roadmap path (clear of the
inflated known obstacles); the road is clear of the true obstacles by the base's radius
only, so the caller checks the robots' footprints along it, and spacing is not implied by
the arc gaps (a trail can fold round an obstacle), so ``column_positions`` checks it on the
samples. A wall-aware comm model is checked on the samples too (a corner of a trail can
hide a robot from the next). The tests (``tests/planner/test_column.py``) check the link
bound at every sample on random worlds.

**Reach.** A gap is at most the transit range, or, when tracking error has already left the
network's bottleneck link longer than that (but below R_c), at most that link
(``column_reach``): the column then keeps every link no longer than the network needs now,
the rule the trajectory stage keeps for a link that starts long.

**When there is no column** (``NoColumn``): a robot has no known path within the range of
any strung vertex (the pack is linked through a wall, or the road runs where the pack's
paths cannot reach it), or two robots would come closer than the spacing. The run then
ends with that reason ("the pack cannot keep up with the base").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import minimum_spanning_tree

from core.comm import CommModel
from core.polyline import arc_lengths, path_length
from core.types import Points2D
from planner.convoy import LINK_SLACK, build_chain, robot_distances, robot_path
from planner.paths import Roadmap

STEP_FRACTIONS = (1.0, 0.5, 0.25)
"""Fractions of the asked duration tried when the full one would bring two robots too close."""


@dataclass(frozen=True)
class Column:
    """The robots strung behind the base.

    Attributes:
        parents: ``(N,)`` each robot's parent: another robot, or ``N`` for the base.
        trails: ``trails[i]`` the ``(K, 2)`` polyline from robot ``i`` to the end of the road [map units].
        gaps: ``(N,)`` the arc length from robot ``i`` to its parent along its trail [map units].
    """

    parents: npt.NDArray[np.int64]
    trails: list[Points2D]
    gaps: npt.NDArray[np.float64]

    @property
    def edges(self) -> npt.NDArray[np.int64]:
        """``(N, 2)`` the (parent, robot) links, the base as vertex ``N``."""
        robots = np.arange(len(self.parents), dtype=np.int64)
        return np.column_stack([self.parents, robots])


@dataclass(frozen=True)
class NoColumn:
    """Why the pack cannot follow the base in a column: said in the run's termination."""

    reason: str


def build_column(
    positions: Points2D, base: Points2D, road: Points2D, roadmap: Roadmap, transit_range: float
) -> Column | NoColumn:
    """String the robots at ``(N, 2)`` ``positions`` behind the base at ``(2,)`` ``base``.

    Args:
        positions: where the robots stand [map units].
        base: where the base stands now, ``road[0]`` [map units].
        road: ``(K, 2)`` the base's route ahead, from ``base`` [map units].
        roadmap: the known obstacles' roadmap.
        transit_range: the longest path a robot may have to its parent [map units].
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    count = len(positions)
    sources = np.vstack([positions, np.asarray(base, dtype=np.float64).reshape(1, 2)])
    distances = roadmap.distances_from(sources)
    chain = build_chain(sources, distances, count, road, transit_range)
    parents = np.full(count, -1, dtype=np.int64)
    gaps = np.zeros(count)
    trails: list[Points2D] = [np.empty((0, 2))] * count
    if not chain.left_out:
        for k in range(1, len(chain.order)):
            robot = chain.order[k]
            parents[robot], trails[robot], gaps[robot] = chain.order[k - 1], chain.trails[k], chain.gaps[k]
        return Column(parents, trails, gaps)
    # Prim's order from the base: each robot behind the strung vertex it reaches by the shortest path
    distance, via, launch = robot_distances(sources, distances)  # (N+1, N+1): i to j
    vertex_trails: dict[int, Points2D] = {count: np.asarray(road, dtype=np.float64)}
    while len(vertex_trails) <= count:
        strung = list(vertex_trails)
        left = [robot for robot in range(count) if robot not in vertex_trails]
        gap, robot, parent = min((distance[r, s], r, s) for r in left for s in strung)
        if gap > transit_range + LINK_SLACK:
            return NoColumn(f"r{robot} has no known path within {transit_range:.1f} of the base or of a robot "
                            f"behind it (shortest {gap:.1f})")  # fmt: skip
        connector = robot_path(distances, robot, sources, launch, via, parent)
        vertex_trails[robot] = np.concatenate([connector, vertex_trails[parent][1:]])
        parents[robot], gaps[robot] = parent, path_length(connector)
    return Column(parents, [vertex_trails[robot] for robot in range(count)], gaps)


def column_reach(vertices: Points2D, transit_range: float, comm_range: float) -> float:
    """The longest path gap a column may keep among the ``(V, 2)`` ``vertices`` (robots and base)
    [map units]: the transit range, or the bottleneck link the network needs now if that is
    longer (tracking error can leave a link past the transit range; the column then holds it
    where it is, never longer, as the trajectory stage does), while it is below ``comm_range``."""
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 2)
    gaps = np.linalg.norm(vertices[:, None] - vertices[None], axis=2)
    tree = minimum_spanning_tree(np.maximum(gaps, 1e-9))  # a 0 would drop an edge
    bottleneck = float(tree.max()) if len(vertices) > 1 else 0.0
    return max(transit_range, bottleneck + LINK_SLACK) if bottleneck < comm_range else transit_range


def points_at(polyline: Points2D, arcs: npt.NDArray[np.float64]) -> Points2D:
    """``(S, 2)`` the points ``arcs`` along ``(K, 2)`` ``polyline`` (clamped to its ends) [map units]."""
    polyline = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    cumulative = arc_lengths(polyline)
    return np.column_stack([np.interp(arcs, cumulative, polyline[:, 0]), np.interp(arcs, cumulative, polyline[:, 1])])


def column_positions(
    column: Column, road: Points2D, speed: float, times: npt.NDArray[np.float64], min_separation: float,
    model: CommModel | None = None,
) -> tuple[npt.NDArray[np.float64], Points2D] | NoColumn:  # fmt: skip
    """The ``(S,)`` times kept and ``(S, N, 2)`` every robot's position then in the column move
    (robot ``i`` at arc ``speed * t`` of its trail), or why not.

    The ``times`` are cut short (``STEP_FRACTIONS``) when two robots would come closer than
    ``min_separation`` (or than they stand at the start); NoColumn if even the shortest
    does. Under a wall-aware ``model`` every link must hold at every sample.
    """
    road = np.asarray(road, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    count = len(column.parents)
    for fraction in STEP_FRACTIONS:
        kept = times[times <= fraction * times[-1] + 1e-9]
        arcs = speed * kept
        ahead = np.stack([points_at(trail, arcs) for trail in column.trails], axis=1)  # (S, N, 2)
        gaps = np.linalg.norm(ahead[:, :, None] - ahead[:, None], axis=3)  # (S, N, N)
        least = np.minimum(min_separation, gaps[0]) - 1e-6
        np.fill_diagonal(least, -np.inf)
        if np.all(gaps >= least[None]):
            break
    else:
        i, j = np.unravel_index(np.argmin(gaps.min(axis=0) - least), least.shape)
        return NoColumn(f"r{i} and r{j} would come closer than {min_separation:.1f} on the road")
    if model is not None and not model.convex:
        vertices = np.concatenate([ahead, points_at(road, arcs)[:, None]], axis=1)  # the base is vertex N
        edges = column.edges
        linked = model.linked(vertices[:, edges[:, 0]].reshape(-1, 2), vertices[:, edges[:, 1]].reshape(-1, 2))
        if not linked.all():
            robot = int(edges[np.flatnonzero(~linked.reshape(len(kept), count).all(axis=0))[0], 1])
            return NoColumn(f"the comm model drops r{robot}'s link on the road")
    return kept, ahead
