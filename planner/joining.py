"""The shortest joint motion that rejoins a split network: each group translates rigidly.

After a scripted fault the network (working robots, then the external nodes) falls into
*groups*, its connected components where they stand now. A *joining* is a motion that
makes it one network again. This module finds the shortest one in a precise family:

* every group G moves by one straight translation ``v_G`` (all its robots by the same
  vector, synchronously), so every link and every spacing inside a group stays exactly
  as it is at every instant of the move; a group that holds an external node (the base)
  stays, ``v_G = 0``;
* the groups are joined along a *group tree*: for each of its edges (G, H), the bridge is
  the closest pair (a in G, b in H) now, and it must end within the link range,
  ``|a + v_G - b - v_H| <= link_range``;
* "shortest" is the least *time*: the longest displacement ``max_G |v_G|`` (every robot
  drives at the same top speed, so that is the move's duration at full speed), ties
  broken by the total ``sum_G |G| |v_G|`` (the robots' summed path length).

For a given group tree that is a small convex problem (second-order cone), solved with
SLSQP; two mobile groups meet half way, a group that faces the base's group walks the
whole gap. The group trees tried are every spanning tree of the groups when there are at
most ``ENUMERATE_GROUPS`` of them, else the minimum spanning tree of the bridge lengths;
each tree's optimum and, per mobile group, the motion in which only the other groups move
toward it are candidates. A candidate is *feasible* when every moving robot's straight
segment and target are clear of the known inflated obstacles and inside the map, the
targets keep ``min_separation`` (and so does the synchronous straight motion, at every
instant), and the targets form one network under the comm model within the link range.

The feasible candidate with the least (time, total) is returned, or None. The caller
(``planner/reconnect.py``) compares it with the draw-in and keeps the shorter one.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from core.comm import CommModel
from core.types import Points2D
from planner.graph import is_connected
from planner.paths import Roadmap

ENUMERATE_GROUPS = 4
"""Up to this many groups every spanning tree of them is tried (16 trees for 4), beyond it
only the minimum spanning tree of the bridge lengths."""

AIM = 1e-6
"""A bridge aims this far inside the link range, so that float error never leaves it out [map units]."""

SECONDARY = 1e-3
"""Weight of the summed squared displacements beside the longest one: a tie-break only."""

Edge = tuple[int, int]


def bridges(positions: Points2D, labels: npt.NDArray[np.intp]) -> tuple[np.ndarray, np.ndarray]:
    """The closest pair of every two groups: ``(G, G)`` its length and ``(G, G, 2)`` its two vertices
    (``pair[g, h] = (a, b)``, a in g and b in h)."""
    count = int(labels.max(initial=0)) + 1
    gaps = np.linalg.norm(positions[:, None] - positions[None], axis=2)
    length = np.full((count, count), np.inf)
    pair = np.full((count, count, 2), -1, dtype=np.intp)
    for g, h in combinations(range(count), 2):
        rows, columns = np.flatnonzero(labels == g), np.flatnonzero(labels == h)
        block = gaps[np.ix_(rows, columns)]
        i, j = np.unravel_index(int(np.argmin(block)), block.shape)
        length[g, h] = length[h, g] = block[i, j]
        pair[g, h] = rows[i], columns[j]
        pair[h, g] = columns[j], rows[i]
    return length, pair


def group_trees(length: np.ndarray) -> list[list[Edge]]:
    """The group trees to try: all spanning trees of the groups, or the minimum one (module docstring)."""
    count = len(length)
    if count <= ENUMERATE_GROUPS:
        trees = []
        for edges in combinations(list(combinations(range(count), 2)), count - 1):
            graph = np.zeros((count, count))
            for g, h in edges:
                graph[g, h] = 1.0
            if connected_components(csr_matrix(graph), directed=False)[0] == 1:
                trees.append(list(edges))
        return trees
    mst = minimum_spanning_tree(csr_matrix(np.where(np.isfinite(length), np.maximum(length, 1e-12), 0.0))).tocoo()
    return [sorted((int(min(g, h)), int(max(g, h))) for g, h in zip(mst.row, mst.col, strict=True))]


def optimal_shifts(
    positions: Points2D, tree: list[Edge], pair: np.ndarray, mobile: npt.NDArray[np.bool_], reach: float
) -> np.ndarray | None:
    """``(G, 2)`` the translations of least (longest, total) that close every bridge of ``tree``, or None.

    Starts from :func:`anchored_shifts` (feasible) and polishes by SLSQP; its answer is kept
    only if it closes every bridge and is no longer than the start.
    """
    count = len(mobile)
    movers = np.flatnonzero(mobile)
    if len(movers) == 0:
        return None
    anchor = int(np.flatnonzero(~mobile)[0]) if not mobile.all() else None
    start = anchored_shifts(positions, tree, pair, mobile, anchor if anchor is not None else int(movers[0]), reach)
    if start is None:
        return None
    ends = [(positions[pair[g, h, 0]], positions[pair[g, h, 1]], g, h) for g, h in tree]

    def shifts_of(x: np.ndarray) -> np.ndarray:
        shifts = np.zeros((count, 2))
        shifts[movers] = x[:-1].reshape(-1, 2)
        return shifts

    def gap_rows(x: np.ndarray) -> np.ndarray:
        shifts = shifts_of(x)
        return np.array([reach**2 - float(np.sum((a + shifts[g] - b - shifts[h]) ** 2)) for a, b, g, h in ends])

    def time_rows(x: np.ndarray) -> np.ndarray:
        return x[-1] ** 2 - np.sum(x[:-1].reshape(-1, 2) ** 2, axis=1)

    x0 = np.append(start[movers].ravel(), float(np.linalg.norm(start, axis=1).max()))
    result = minimize(
        lambda x: x[-1] + SECONDARY * float(np.sum(x[:-1] ** 2)) / max(reach, 1.0),
        x0,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": gap_rows}, {"type": "ineq", "fun": time_rows}],
        bounds=[(None, None)] * (len(x0) - 1) + [(0.0, None)],
        options={"maxiter": 100, "ftol": 1e-9},
    )
    polished = shifts_of(result.x)
    if not closes(positions, tree, pair, polished, reach) or cost(polished) > cost(start):
        return start
    return polished


def anchored_shifts(
    positions: Points2D, tree: list[Edge], pair: np.ndarray, mobile: npt.NDArray[np.bool_], root: int, reach: float
) -> np.ndarray | None:
    """``(G, 2)`` translations with group ``root`` still: walking ``tree`` out from it, each group
    moves straight toward its parent's moved bridge end until that bridge is ``reach`` long.
    None if a group that must move cannot (it holds a node)."""
    count = len(mobile)
    neighbours: list[list[int]] = [[] for _ in range(count)]
    for g, h in tree:
        neighbours[g].append(h)
        neighbours[h].append(g)
    shifts = np.zeros((count, 2))
    done = np.zeros(count, dtype=bool)
    done[root] = True
    frontier = [root]
    while frontier:
        parent = frontier.pop(0)
        for child in sorted(neighbours[parent]):
            if done[child]:
                continue
            a = positions[pair[child, parent, 0]]  # the child's end, where it stands
            b = positions[pair[child, parent, 1]] + shifts[parent]  # the parent's end, moved
            gap = float(np.linalg.norm(b - a))
            shift = (b - a) * max(gap - reach, 0.0) / max(gap, 1e-12)
            if np.any(shift != 0.0) and not mobile[child]:
                return None
            shifts[child] = shift
            done[child] = True
            frontier.append(child)
    return shifts


def closes(positions: Points2D, tree: list[Edge], pair: np.ndarray, shifts: np.ndarray, reach: float) -> bool:
    """True when every bridge of ``tree`` is at most ``reach`` (plus float slack) long after ``shifts``."""
    for g, h in tree:
        a, b = positions[pair[g, h, 0]] + shifts[g], positions[pair[g, h, 1]] + shifts[h]
        if np.linalg.norm(a - b) > reach + 10 * AIM:
            return False
    return True


def cost(shifts: np.ndarray, sizes: np.ndarray | None = None) -> tuple[float, float]:
    """(longest, total) displacement of ``(G, 2)`` group translations; ``sizes`` weights the total."""
    norms = np.linalg.norm(shifts, axis=1)
    weights = np.ones(len(norms)) if sizes is None else sizes
    return float(norms.max(initial=0.0)), float(np.sum(weights * norms))


def closest_approach(starts: Points2D, targets: Points2D) -> float:
    """The least distance of any two robots moving straight and synchronously from ``starts`` to ``targets``."""
    if len(starts) < 2:
        return float("inf")
    first, second = np.triu_indices(len(starts), k=1)
    here = starts[first] - starts[second]
    along = (targets[first] - targets[second]) - here
    squared = np.sum(along * along, axis=1)
    fraction = np.clip(-np.sum(here * along, axis=1) / np.where(squared > 0, squared, 1.0), 0.0, 1.0)
    return float(np.linalg.norm(here + fraction[:, None] * along, axis=1).min())


def shortest_joining(
    positions: Points2D,
    labels: npt.NDArray[np.intp],
    robot_count: int,
    roadmap: Roadmap,
    model: CommModel,
    link_range: float,
    min_separation: float,
) -> Points2D | None:
    """``(V, 2)`` the targets of the shortest feasible joining (module docstring), or None.

    Args:
        positions: ``(V, 2)`` where every vertex stands now: robots, then fixed nodes [map units].
        labels: ``(V,)`` each vertex's group.
        robot_count: how many vertices are robots (the first ones); the others never move.
        roadmap: the known inflated obstacles.
        model: the comm model the targets must be one network under.
        link_range: the longest link at the targets [map units].
        min_separation: the least distance between two robots, at the targets and on the way [map units].
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    count = int(labels.max(initial=0)) + 1
    if count < 2:
        return None
    mobile = np.array([not np.any(np.flatnonzero(labels == g) >= robot_count) for g in range(count)])
    sizes = np.bincount(labels, minlength=count).astype(np.float64)
    length, pair = bridges(positions, labels)
    reach = link_range - AIM
    candidates: list[np.ndarray] = []
    for tree in group_trees(length):
        best = optimal_shifts(positions, tree, pair, mobile, reach)
        if best is not None:
            candidates.append(best)
        for root in np.flatnonzero(mobile).tolist() if mobile.all() else []:
            anchored = anchored_shifts(positions, tree, pair, mobile, int(root), reach)
            if anchored is not None:
                candidates.append(anchored)
    robots = positions[:robot_count]
    spacing = min(min_separation, closest_approach(robots, robots))  # never ask for more than there is now
    for shifts in sorted(candidates, key=lambda s: cost(s, sizes)):  # the shortest feasible one
        targets = positions + shifts[labels]
        moving = np.flatnonzero(np.any(shifts[labels][:robot_count] != 0.0, axis=1))
        if (
            np.all(roadmap.is_clear(targets[moving]))
            and np.all(roadmap.segments_clear(positions[moving], targets[moving]))
            and closest_approach(robots, targets[:robot_count]) >= spacing - 1e-9
            and is_connected(targets, model, link_range)
        ):
            return targets
    return None
