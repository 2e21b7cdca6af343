"""The merge: a pack linked by radio but split by paths walks one path group to another (issue #11).

Used by the pack planner's Algorithm 3 when neither the convoy's chain nor its gather
(``planner/convoy.py``) can string the pack, and only with one of issue 11's opt-in rules.
``merge_move`` argues its safety and progress; ``tests/planner/test_convoy.py`` checks them.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from scipy.sparse.csgraph import connected_components

from core.comm import CommModel
from core.polyline import path_length, point_along
from core.types import Points2D
from planner.convoy import (
    LINK_SLACK,
    MIN_STEP,
    STEP_FRACTIONS,
    Chain,
    ConvoyMove,
    build_chain,
    convoy_move,
    robot_distances,
    robot_path,
)
from planner.graph import spanning_tree
from planner.motion import TAUS, motion_admissible, synchronous_samples
from planner.paths import SourceDistances


def path_groups(distance: np.ndarray, transit_range: float) -> tuple[int, np.ndarray]:
    """The pack's path groups from ``robot_distances``' ``(N, N)`` matrix: robots joined by known
    paths of at most ``transit_range``; their count and each robot's label."""
    symmetric = np.minimum(distance, distance.T)
    within = np.isfinite(symmetric) & (symmetric <= transit_range + LINK_SLACK)
    count, labels = connected_components(within, directed=False)
    return int(count), labels


def merge_move(
    positions: Points2D,
    distances: SourceDistances,
    transit_range: float,
    step: float,
    min_separation: float,
    model: CommModel,
) -> ConvoyMove | None:
    """Walk the pack's smallest path group, as a convoy, toward the nearest robot of another.

    The pack is linked by radio but *split by paths*: its robots fall into groups that no
    known path of at most ``transit_range`` joins (robots in a corridor linked through a
    wall to robots in the room beside it), so neither ``build_chain`` nor ``gather_move``
    can string it. The smallest group G walks toward the robot t outside it nearest by
    path: G's robot nearest t heads the convoy along its shortest path to t, and the rest
    of G chain behind it (``build_chain`` on G). G's links to the rest are radio links
    that no trail carries, so one *bridge* is kept instead: a pair (g in G, h not in G),
    h standing still, whose distance stays within ``transit_range`` at every synchronous
    sample of the move (checked, the step shortened by ``STEP_FRACTIONS`` if no pair holds).

    **Safety.** G's own links are convoy links (at most their arc gap, ``convoy_move``); the
    bridge is checked at every sample; every other link has both ends still. So the tree
    (G's chain, the bridge, and a spanning tree of the rest, which do not move) stays
    within ``transit_range`` at every sample. **Progress.** Each merge shortens the head's
    path to t by the step (at least ``MIN_STEP``), so G reaches t's group, and the number
    of groups falls, unless no bridge holds over even a quarter step; the pack planner then
    walks back (``retreat_move``). None when the pack is one group or no move is found.
    """
    count = len(positions)
    distance, via, launch = robot_distances(positions, distances)
    symmetric = np.minimum(distance, distance.T)
    groups_count, labels = path_groups(distance, transit_range)
    if groups_count < 2:
        return None
    sizes = np.bincount(labels, minlength=groups_count)
    for group in np.argsort(sizes, kind="stable"):
        members = np.flatnonzero(labels == group)
        outside = np.flatnonzero(labels != group)
        gaps = symmetric[np.ix_(members, outside)]
        if not np.isfinite(gaps).any():
            continue
        row, col = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
        head, target = int(members[row]), int(outside[col])
        route = robot_path(distances, head, positions, launch, via, target)
        remaining = path_length(route) - min_separation
        if remaining < MIN_STEP:
            continue
        route = point_along(route, remaining)[1]  # stop short of t
        # SourceDistances restricted to G's robots (the same calls build_chain makes)
        local = cast(SourceDistances, _Subset(distances, members))
        chain = build_chain(positions[members], local, int(row), route, transit_range)
        if chain.left_out:
            continue
        chain = Chain([int(members[k]) for k in chain.order], chain.trails, chain.gaps, [])
        for fraction in STEP_FRACTIONS:
            move = convoy_move(chain, step * fraction, min_separation, positions)
            if move is None:
                continue
            # the others stand still: G's motion must keep its spacing from them too
            samples = {int(r): synchronous_samples(move.paths[r]) for r in members}
            still_others = [np.repeat(positions[h][None], len(TAUS), axis=0) for h in outside]
            if not all(motion_admissible(samples[r], None, still_others, np.inf, min_separation) for r in samples):
                continue
            bridge = _bridge(samples, positions, outside, transit_range, model)
            if bridge is None:
                continue
            rest = _still_tree(positions, outside, transit_range, model)
            if rest is None:
                break  # the others are linked only through G: one bridge cannot hold them
            edges = np.vstack([move.edges, np.array([bridge], dtype=np.int64), rest.reshape(-1, 2)])
            paths = [move.paths[r] if labels[r] == group else positions[r][None].copy() for r in range(count)]
            return ConvoyMove(move.targets, paths, edges, move.step)
    return None


def _still_tree(positions: Points2D, robots: np.ndarray, transit_range: float, model: CommModel) -> np.ndarray | None:
    """``(E, 2)`` a spanning tree of ``robots`` (standing still) with links of at most
    ``transit_range``, as pack indices; None if they are not linked that way among themselves."""
    if len(robots) == 1:
        return np.empty((0, 2), dtype=np.int64)
    order, parent = spanning_tree(positions[robots], 0, transit_range, model)
    edges = np.array([(int(robots[parent[c]]), int(robots[c])) for c in order[1:]], dtype=np.int64)
    lengths = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
    return edges if bool(np.all(lengths <= transit_range)) else None


def _bridge(
    samples: dict[int, Points2D], positions: Points2D, outside: np.ndarray, transit_range: float, model: CommModel
) -> tuple[int, int] | None:
    """A pair (h outside, g moving) within ``transit_range`` (and linked by ``model``) at every
    sample, the shortest longest gap first; None if there is none."""
    best: tuple[float, tuple[int, int]] | None = None
    for robot, motion in samples.items():
        for other in outside:
            still_here = np.repeat(positions[other][None], len(motion), axis=0)
            longest = float(np.linalg.norm(motion - still_here, axis=1).max())
            if longest <= transit_range and bool(model.linked(motion, still_here).all()):
                if best is None or longest < best[0]:
                    best = (longest, (int(other), robot))
    return None if best is None else best[1]


class _Subset:
    """``SourceDistances`` restricted to some of its sources (the robots of one path group)."""

    def __init__(self, distances: SourceDistances, members: np.ndarray) -> None:
        self._distances, self._members = distances, members
        self.roadmap = distances.roadmap

    def to_all(self, targets: Points2D) -> tuple[np.ndarray, np.ndarray]:
        distance, via = self._distances.to_all(targets)
        return distance[self._members], via[self._members]

    def to(self, source: int, targets: Points2D) -> tuple[np.ndarray, np.ndarray]:
        return self._distances.to(int(self._members[source]), targets)

    def path(self, source: int, target: Points2D, via: int) -> Points2D:
        return self._distances.path(int(self._members[source]), target, via)
