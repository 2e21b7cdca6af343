"""The convoy: how the pack travels to a frontier goal without a link ever breaking.

Algorithm 3 of the paper moves one leader toward a frontier goal and chains the rest
behind it with the DFS of Algorithm 2. In a corridor or a doorway that chain can fail:
the candidate circles around each parent lie mostly inside the walls, nobody can
follow, and the pack wedges at the mouth. The pack planner then uses the convoy, which
replaces the circles by one polyline.

**Chain** (``build_chain``). Starting at a head (the leader, or the first robot, nearest
the goal first, that strings everyone), a robot joins at the tail when its shortest path
(on the known map, clear of the inflated obstacles) to the tail is at most the range, or
slots in between two chained robots when its paths to both are. Robot ``k`` of the chain
gets the *trail*

    trail_k = path(k -> k-1) + trail_{k-1},    trail_0 = the head's route to the goal,

so every trail ends at the goal and robot ``k - 1`` stands on ``trail_k`` exactly
``gap_k = |path(k -> k-1)|`` of arc length ahead of robot ``k``.

**Move** (``convoy_move``). Every robot advances the same arc length ``s`` along its own
trail (its path is the first ``s`` of the trail), ``s`` = ``step`` or the head's remaining
route, whichever is shorter. Under the synchronous schedule (the trajectory stage's
fallback) all paths have the same length, so all robots move at one speed.

**Guarantee (safety).** At every moment robots ``k`` and ``k - 1`` are on the same
polyline ``trail_k`` at arc distance ``gap_k`` (both advanced the same ``s``), and the
straight distance between two points of a polyline is at most the arc length between
them, so every chain link is at most ``gap_k <= range`` throughout the move and at the
targets. Every path is a piece of a roadmap path, so it is clear of the inflated known
obstacles. Spacing is not implied by the arc gaps (a trail may fold back round an
obstacle), so it is checked on the synchronous samples and the step is shortened (1,
1/2, 1/4 of ``step``) if needed. The gather and the retreat below argue their own safety.

**Guarantee (progress), and where it stops.** If the goal is reachable by the head's
footprint and the chain holds every robot, the head's remaining route shrinks by
``s >= MIN_STEP`` each iteration unless the minimum separation forbids even a quarter step, and a chain
stays a chain while it moves (the gaps do not change) until a newly seen obstacle
lengthens a path. When no chain holds everyone, ``gather_move`` walks the leaves of the
shortest-path spanning tree in to their parents; each walk shortens the tree, so repeated
gathers end in a pack tight enough to chain. A pack linked by radio but split by paths
walks one path group to another (``planner/merge.py``). When no such tree exists, the pack is
*tethered*: two robots linked by radio through a wall the pack saw only after they got
there; ``retreat_move`` walks the recorded moves back, each checked, to where paths join
them again. What this does not cover, said plainly: a tether older than the recorded
moves, and robots standing where the roadmap cannot plan (inside an obstacle's inflation
on both ends of a link); the pack planner then falls back to drawing in. Tests:
``tests/planner/test_convoy.py`` (safety of every move on random worlds) and
``tests/planner/test_liveness.py`` (runs on random worlds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree

from core.comm import CommModel
from core.polyline import path_length, point_along
from core.types import Points2D
from planner.graph import spanning_tree, tree_edges
from planner.motion import links_hold, longest_gap, motion_admissible, synchronous_samples
from planner.paths import SourceDistances

STEP_FRACTIONS = (1.0, 0.5, 0.25)
"""Fractions of ``step`` tried when the full step would bring two robots too close."""

LINK_SLACK = 1e-6
"""Float slack on a path gap: the DFS places robots at exactly the link range [map units]."""

OFF_PATH = 1.0
"""A robot further than this from its last path did not get here along it [map units]."""

MIN_STEP = 0.25
"""A convoy step shorter than this is no progress [map units]."""


@dataclass(frozen=True)
class Chain:
    """The robots strung behind the leader.

    Attributes:
        order: robot indices, leader first; robot ``order[k - 1]`` is ``order[k]``'s parent.
        trails: ``trails[k]`` the ``(K, 2)`` polyline from ``order[k]`` to the goal [map units].
        gaps: ``gaps[k]`` the arc length from ``order[k]`` to ``order[k - 1]`` along its trail
            (``gaps[0] = 0``) [map units].
        left_out: robots that could not join (their path to the tail is too long).
    """

    order: list[int]
    trails: list[Points2D]
    gaps: list[float]
    left_out: list[int]


@dataclass(frozen=True)
class ConvoyMove:
    """One convoy iteration: every robot's path and target, and the chain's tree edges."""

    targets: Points2D
    paths: list[Points2D]
    edges: np.ndarray
    step: float


def best_chain(
    positions: Points2D, distances: SourceDistances, leader: int, goal: Points2D, transit_range: float
) -> Chain:
    """The chain headed by ``leader`` if it holds every robot, else the first full chain
    headed by another robot (nearest the goal first), else ``leader``'s partial chain.

    A robot ahead in a corridor may be out of path reach of the others while the one at
    the corridor's mouth can string them all behind it.
    """
    to_goal, via = distances.to_all(np.asarray(goal, dtype=np.float64).reshape(1, 2))
    heads = [leader] + [int(i) for i in np.argsort(to_goal[:, 0], kind="stable") if i != leader]
    first: Chain | None = None
    for head in heads:
        if not np.isfinite(to_goal[head, 0]):
            continue
        route = distances.path(head, goal, int(via[head, 0]))
        chain = build_chain(positions, distances, head, route, transit_range)
        if not chain.left_out:
            return chain
        first = chain if first is None else first
    assert first is not None, "the leader has a route to the goal"
    return first


def robot_distances(positions: Points2D, distances: SourceDistances) -> tuple[np.ndarray, np.ndarray, Points2D]:
    """``(N, N)`` shortest-path lengths between robots i and j, their ``via``, and the targets used.

    A robot standing inside an inflated obstacle (a wall seen only when it got there) is
    reached at the point where it would leave the inflation, plus the straight step to it:
    its own body is there, so that step is free. When that point cannot be reached either,
    the path from j to i is used backwards (``robot_path``).
    """
    positions = np.asarray(positions, dtype=np.float64)
    launch = distances.roadmap.escape(positions)
    distance, via = distances.to_all(launch)
    distance = distance + np.linalg.norm(launch - positions, axis=1)[None, :]
    return np.where(np.isfinite(distance), distance, distance.T), via, launch


def robot_path(
    distances: SourceDistances, robot: int, positions: Points2D, launch: Points2D, via: np.ndarray, to: int
) -> Points2D:
    """``(K, 2)`` the shortest path from ``robot`` to robot ``to``'s position (see ``robot_distances``)."""
    forward = distances.to(robot, launch[to][None])[0][0]
    if not np.isfinite(forward):
        return robot_path(distances, to, positions, launch, via, robot)[::-1].copy()
    path = distances.path(robot, launch[to], int(via[robot, to]))
    if np.linalg.norm(launch[to] - positions[to]) > 1e-9:
        path = np.vstack([path, positions[to][None]])
    return path


def build_chain(
    positions: Points2D, distances: SourceDistances, leader: int, route: Points2D, transit_range: float
) -> Chain:
    """String the robots behind ``leader`` by shortest paths of at most ``transit_range``.

    A robot joins at the tail when its path to the tail is short enough (nearest first),
    else between two consecutive robots when its paths to both are (cheapest first), so a
    pack spread round a hub still forms one chain.

    Args:
        positions: ``(N, 2)`` where the robots stand [map units].
        distances: shortest paths from each robot (sources in the order of ``positions``).
        leader: the robot at the head.
        route: ``(K, 2)`` the leader's path to the goal [map units].
        transit_range: the longest path a robot may have to its predecessor [map units].
    """
    distance, via, launch = robot_distances(positions, distances)  # (N, N): robot i to robot j
    reach = distance <= transit_range + LINK_SLACK
    order = [leader]
    left = [i for i in range(len(positions)) if i != leader]
    while left:
        tail = order[-1]
        at_tail = [r for r in left if reach[r, tail]]
        if at_tail:
            robot = min(at_tail, key=lambda r: distance[r, tail])
            order.append(robot)
        else:
            # between order[j - 1] (ahead) and order[j]: r follows order[j - 1], order[j] follows r
            options = [
                (distance[r, order[j - 1]] + distance[order[j], r], r, j)
                for r in left
                for j in range(1, len(order))
                if reach[r, order[j - 1]] and reach[order[j], r]
            ]
            if not options:
                break
            _, robot, j = min(options)
            order.insert(j, robot)
        left.remove(robot)
    trails, gaps = [np.asarray(route, dtype=np.float64)], [0.0]
    for k in range(1, len(order)):
        robot, ahead = order[k], order[k - 1]
        connector = robot_path(distances, robot, positions, launch, via, ahead)
        trails.append(np.concatenate([connector, trails[-1][1:]]))
        gaps.append(float(path_length(connector)))
    return Chain(order, trails, gaps, left)


def path_joined(positions: Points2D, distances: SourceDistances, max_gap: float) -> bool:
    """False if the pack is *tethered*: its robots split into groups that no known path of at
    most ``max_gap`` joins. A pair with no path at all (both robots stand inside inflated
    obstacles, where the roadmap cannot plan) counts as joined when the two are within
    ``max_gap``: that is no evidence of a wall between them, and walking back would not help."""
    distance, _, _ = robot_distances(positions, distances)
    symmetric = np.minimum(distance, distance.T)
    straight = np.linalg.norm(positions[:, None] - positions[None], axis=2)
    joined = (symmetric <= max_gap + LINK_SLACK) | (np.isinf(symmetric) & (straight <= max_gap + LINK_SLACK))
    return bool(connected_components(joined, directed=False)[0] == 1)


def convoy_move(
    chain: Chain, step: float, min_separation: float, positions: Points2D, model: CommModel | None = None
) -> ConvoyMove | None:
    """Advance the whole chain ``step`` (or less) along its trails; None if it cannot.

    None when a robot was left out of the chain, when the leader has no route left, or
    when even the shortest step would bring two robots closer than ``min_separation`` (or closer
    than they already stand). Given a ``model`` that is not convex (line of sight, path loss),
    a step is also shortened until every chain link holds under it at every refined instant
    (``links_hold``): the arc-gap bound above is a distance bound, and a chord between two
    robots on a bent trail cuts the corner the trail goes round (or, near the frontier,
    passes unknown cells, which count as wall). The links hold where the chain stands, so a
    shorter step keeps them more often; the disc's links always hold (the bound suffices).
    """
    if chain.left_out:
        return None
    remaining = path_length(chain.trails[0])
    for fraction in STEP_FRACTIONS:
        advance = min(step * fraction, remaining)
        if advance < MIN_STEP:
            return None
        paths = [point_along(trail, advance)[1] for trail in chain.trails]
        samples = [synchronous_samples(path) for path in paths]
        if all(
            motion_admissible(samples[k], None, samples[:k], np.inf, min_separation) for k in range(1, len(samples))
        ):
            targets = np.array(positions, dtype=np.float64, copy=True)
            for robot, path in zip(chain.order, paths, strict=True):
                targets[robot] = path[-1]
            ordered = [np.empty((0, 2))] * len(positions)
            for robot, path in zip(chain.order, paths, strict=True):
                ordered[robot] = path
            edges = np.array([(chain.order[k - 1], chain.order[k]) for k in range(1, len(chain.order))],
                             dtype=np.int64).reshape(-1, 2)  # fmt: skip
            if model is not None and not links_hold(paths, np.array(
                    [(k - 1, k) for k in range(1, len(paths))], dtype=np.int64), model):  # fmt: skip
                continue
            return ConvoyMove(targets, ordered, edges, advance)
    return None


def gather_move(
    positions: Points2D, distances: SourceDistances, root: int, transit_range: float, min_separation: float
) -> ConvoyMove | None:
    """The gather step: the leaves of the shortest-path spanning tree walk in to their parents.

    The tree spans the robots with shortest-path links of at most ``transit_range``
    (None if there is none). Every leaf moves along its shortest path toward its parent,
    which stays, and stops ``min_separation`` of arc length short of it; a leaf that would come
    closer than ``min_separation`` to another robot stays. **Safety:** a leaf's only link is to
    its parent, which does not move, and the straight distance to the parent is at most
    the arc length left on the path, which only shrinks from the path gap (<= ``transit_range``);
    every other link keeps both ends still. So every link stays within ``transit_range`` at
    any timing. **Progress:**
    each leaf that moves shortens the tree by the arc it walks, so repeated gathers pack the
    robots until a chain (``build_chain``) holds them all.
    """
    count = len(positions)
    distance, via, launch = robot_distances(positions, distances)
    symmetric = np.minimum(distance, distance.T)
    within = np.isfinite(symmetric) & (symmetric <= transit_range + LINK_SLACK)
    usable = np.where(within, np.maximum(symmetric, 1e-9), 0.0)
    np.fill_diagonal(usable, 0.0)
    tree = minimum_spanning_tree(usable)
    order, parent = breadth_first_order(tree + tree.T, root, directed=False)
    if len(order) < count:
        return None
    has_child = np.zeros(count, dtype=bool)
    has_child[parent[parent >= 0]] = True
    paths = [positions[i][None].copy() for i in range(count)]
    moved = False
    for robot in (int(i) for i in order[1:]):
        if has_child[robot]:
            continue
        up = int(parent[robot])
        if not np.isfinite(distance[robot, up]):
            continue
        toward = robot_path(distances, robot, positions, launch, via, up)
        walk = path_length(toward) - min_separation
        if walk < MIN_STEP:
            continue
        path = point_along(toward, walk)[1]
        others = [synchronous_samples(p) for i, p in enumerate(paths) if i != robot]
        if motion_admissible(synchronous_samples(path), None, others, np.inf, min_separation):
            paths[robot], moved = path, True
    if not moved:
        return None
    targets = np.array([path[-1] for path in paths])
    edges = np.array([(int(parent[c]), int(c)) for c in order[1:]], dtype=np.int64).reshape(-1, 2)
    return ConvoyMove(targets, paths, edges, 0.0)


def retreat_move(
    positions: Points2D,
    earlier: Points2D,
    earlier_paths: list[Points2D],
    transit_range: float,
    model: CommModel,
    min_separation: float,
    edges: np.ndarray | None = None,
    restore_gaps: bool = True,
) -> ConvoyMove | None:
    """Undo the previous iteration's motion: every robot walks its last path back to where it started.

    The way back out of a tether. A robot can end up linked by radio through a wall that
    the pack only saw after it got there; no path on the known map then joins it to the
    others within the link range, and neither the chain nor the gather can move it. The
    configurations the pack has stood in were all connected, so walking back along the
    paths that brought it is the one motion known to lead out. The reversed synchronous
    schedule is *checked* (every link of the spanning tree within ``max(transit_range,
    its length now)``, the minimum separation kept) rather than assumed, since the forward motion was
    timed by the trajectory stage and may have been cut short by a halt. Successive calls
    walk further back, one recorded move each, until the pack is joined again. None if the check
    fails or nobody would move.

    Args:
        positions: ``(N, 2)`` where the robots stand now [map units].
        earlier: ``(N, 2)`` where they stood when the previous plan was made [map units].
        earlier_paths: that plan's path of each robot, from ``earlier[i]`` [map units].
        transit_range: the longest a link may get while moving [map units].
        model: the comm model, for the spanning tree when the pack stands further apart.
        min_separation: least distance between two robots [map units].
        edges: ``(E, 2)`` the tree the previous move kept (None: a spanning tree of ``positions``).
    """
    paths = []
    for here, start, path in zip(positions, earlier, earlier_paths, strict=True):
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        # the robot stopped somewhere on its path: walk back from there over the vertices it has
        # passed. Not via the nearest vertex: that may lie ahead, toward the wall a halt stopped it
        # short of, and a walk back that first drives on into it is refused (issue #11)
        off, segment = _off_path_segment(here, path)
        if off > OFF_PATH:
            return None  # the robot is not on that path: this is not the move that brought it
        back = np.vstack([here[None], path[: segment + 1][::-1]])
        back = back[np.concatenate([[True], np.linalg.norm(np.diff(back, axis=0), axis=1) > 1e-9])]
        paths.append(back if np.linalg.norm(back[-1] - start) < 1e-6 else np.vstack([back, start[None]]))
    if all(path_length(p) < MIN_STEP for p in paths):
        return None
    if edges is None:
        order, parent = spanning_tree(positions, 0, transit_range, model)
        edges = tree_edges(order, parent)
    samples = np.stack([synchronous_samples(p) for p in paths])  # (N, S, 2)
    # with restore_gaps, going back to where the pack stood may restore a gap below
    # min_separation it had there; the rewind then tells the trajectory stage (which measures
    # from where the robots stand now) to keep that gap (``PackPlan.min_separation``);
    # exact_spacing passes False. It never stretches a link past
    # the transit range, even to a length the link had there: ``edges`` is the forward move's
    # tree, planned for its targets, and at its start a link of it may have been a longer gap
    # (admitted then only because the move did not stretch it; the pack may have been joined by
    # other pairs), so restoring it would spend the tracking margin (issue #11)
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=3)  # (N, N, S)
    np.einsum("iis->is", gaps)[:] = np.inf
    kept = np.minimum(gaps[..., 0], gaps[..., -1]) if restore_gaps else gaps[..., 0]
    allowed = np.minimum(min_separation, kept)
    if np.any(gaps.min(axis=2) < allowed - 1e-9):
        return None
    for up, down in edges:
        link = gaps[up, down]
        limit = max(transit_range, link[0]) + 1e-9
        if link.max() > limit or longest_gap(paths[up], paths[down]) > limit:
            return None  # exactly: the stage cuts at the first instant a link passes the range
    targets = np.array([p[-1] for p in paths])
    return ConvoyMove(targets, paths, np.asarray(edges, dtype=np.int64).reshape(-1, 2), 0.0)


def _off_path_segment(point: Points2D, path: Points2D) -> tuple[float, int]:
    """Distance from ``(2,)`` point to the ``(K, 2)`` polyline [map units], and the index of its
    nearest segment (the first of equals; 0 for a one-point path)."""
    if len(path) == 1:
        return float(np.linalg.norm(point - path[0])), 0
    start, end = path[:-1], path[1:]
    along = end - start
    fraction = np.clip(np.einsum("ij,ij->i", point - start, along) / np.maximum((along**2).sum(axis=1), 1e-12), 0, 1)
    gaps = np.linalg.norm(start + fraction[:, None] * along - point, axis=1)
    segment = int(np.argmin(gaps))
    return float(gaps[segment]), segment
