"""The squeeze: a robot the roadmap cuts off walks a straight, footprint-clear segment to a radio neighbour (issue #11).

**Why.** The roadmap (``planner/paths.py``) grows each traced obstacle outline by the simplification
tolerance, simplifies it, and inflates it by the robot radius plus ``clearance``: about 4 units on
the default ranges, where the footprint needs 2 (its radius) and the execution guard 2.5
(``core.grid.FOOTPRINT_SLACK``). A gap between two obstacles as wide as 2 * 3.6 is therefore open to
the robot and closed on the roadmap. A robot that went through it while the map was optimistic
(one wall of the gap not seen yet) ends up *split by paths* from the pack: linked by radio across
the gap, with every known path to the others going the long way round. Then no move of Algorithm 3
can string it: the chain cannot place it (its parent link through the gap is taut), the convoy and
the gather need paths of at most the transit range, the merge's bridge breaks as soon as it walks
the long way, and the walk back of its move crosses the grown outline. Traced on soak 23 draw 82
(dense 500², map seed 2805, N 8, R_c 29, R_s 14, run seed 7057): from iteration 55 robot 3 stood at
(360.7, 282.8), 20.6 from robot 2 by radio and 103.2 by path (the straight segment between them has
3.0 units of clearance from every known occupied cell, the bottleneck 4.2 from a cell centre); the
pack, anchored at it, cycled unstick and retreat (and the fallback, whose rewind step was refused)
for 240 iterations at 0.33 coverage, its frontier goal 14 units from the leader.

**The move** (``squeeze_move``). For the smallest path group first (groups as in
``planner/merge.py``: no known path of at most the transit range joins them), a robot r of it and a
robot h outside it, nearest first by straight distance d <= ``transit_range``: r walks the straight
segment toward h and stops ``min_separation`` short of it, every other robot stays. The segment is
taken only when the footprint grown by ``SQUEEZE_SLACK`` over the guard's (``walkback.guard_clear``
with ``robot_radius + SQUEEZE_SLACK``) meets no known occupied cell along it and every cell under it
is known free, and when from the target a known path of at most the transit range joins r to h:
the squeeze must end the split, not make another.

**Safety.** The tree is a spanning tree of the robots that stay (every link within the transit
range where they stand, checked; they do not move, so each holds at every instant) plus the link
(h, r). h stays and r moves straight toward it, so their distance falls from d <= ``transit_range``
all the way: the link holds at any timing. r's motion keeps ``min(min_separation, gap now)`` from
every robot, exactly (``motion.clear_of_standing``: the others stand). The segment crosses known
free cells only, with the guard's footprint clear of every known obstacle by ``SQUEEZE_SLACK``
more, so the execution guard has nothing to halt on; the trajectory stage times and checks the move
as any other. Only with a convex comm model (the disc): a wall-aware model's link across a gap
would need its own check (as for the merge).

**Progress.** Each squeeze joins r to h's path group on the known map (checked at the target), so
the number of path groups falls by one, and the pack's own moves (gather, convoy, chain) string
it again. It is tried only after the convoy, the gather and the merge found no move (``follow.py``),
so every pack those moves handle is planned as before.
"""

from __future__ import annotations

import numpy as np

from core.comm import CommModel
from core.grid import FOOTPRINT_SLACK, cells_of, disc_offsets
from core.types import Points2D
from planner.belief import FREE, BeliefMap
from planner.convoy import LINK_SLACK, MIN_STEP, ConvoyMove, robot_distances
from planner.merge import _still_tree, path_groups
from planner.motion import clear_of_standing
from planner.paths import Roadmap, SourceDistances
from planner.walkback import SAMPLE, guard_clear

SQUEEZE_SLACK = 0.5
"""How much wider than the execution guard's footprint (radius + ``FOOTPRINT_SLACK``) the squeeze's
segment must be clear of known obstacles: room for the tracking error [map units]."""


def squeeze_move(
    positions: Points2D,
    distances: SourceDistances,
    belief: BeliefMap,
    robot_radius: float,
    transit_range: float,
    min_separation: float,
    model: CommModel,
) -> ConvoyMove | None:
    """One robot of the smallest path group walks straight to a radio neighbour outside it (module
    docstring); None when the pack is one path group, the model is not convex, or no segment qualifies."""
    positions = np.asarray(positions, dtype=np.float64)
    if not model.convex or len(positions) < 2:
        return None
    count, labels = path_groups(robot_distances(positions, distances)[0], transit_range)
    if count < 2:
        return None
    roadmap = distances.roadmap
    straight = np.linalg.norm(positions[:, None] - positions[None], axis=2)
    sizes = np.bincount(labels, minlength=count)
    for group in np.argsort(sizes, kind="stable"):
        members = np.flatnonzero(labels == group)
        outside = np.flatnonzero(labels != group)
        pairs = sorted((straight[r, h], int(r), int(h)) for r in members for h in outside)
        for gap, robot, toward in pairs:
            if gap > transit_range or gap - min_separation < MIN_STEP:
                continue
            move = _squeeze(positions, robot, toward, roadmap, belief, robot_radius, transit_range,
                            min_separation, model)  # fmt: skip
            if move is not None:
                return move
    return None


def _squeeze(
    positions: Points2D,
    robot: int,
    toward: int,
    roadmap: Roadmap,
    belief: BeliefMap,
    robot_radius: float,
    transit_range: float,
    min_separation: float,
    model: CommModel,
) -> ConvoyMove | None:
    """``robot`` walks straight toward ``toward`` to ``min_separation`` short of it, if that is safe
    and joins them by a known path (module docstring); else None."""
    start, end = positions[robot], positions[toward]
    gap = float(np.linalg.norm(end - start))
    target = start + (end - start) * (gap - min_separation) / gap
    segment = np.stack([start, target])
    if not (known_free(belief, segment, robot_radius + FOOTPRINT_SLACK + SQUEEZE_SLACK)
            and guard_clear(belief, [segment], robot_radius + SQUEEZE_SLACK)):  # fmt: skip
        return None
    rest = np.array([i for i in range(len(positions)) if i != robot])
    if not clear_of_standing([segment], positions[rest], min_separation)[0]:
        return None
    tree = _still_tree(positions, rest, transit_range, model)
    if tree is None:
        return None  # the others are linked only through the robot: it may not leave
    targets = positions.copy()
    targets[robot] = target
    after, _, _ = robot_distances(targets, roadmap.distances_from(targets))
    if not min(after[robot, toward], after[toward, robot]) <= transit_range + LINK_SLACK:
        return None  # the segment does not end the split
    paths = [positions[i][None].copy() for i in range(len(positions))]
    paths[robot] = segment
    edges = np.vstack([tree.reshape(-1, 2), np.array([[toward, robot]], dtype=np.int64)])
    return ConvoyMove(targets, paths, edges, gap - min_separation)


def known_free(belief: BeliefMap, segment: Points2D, radius: float) -> bool:
    """Whether every cell a disc of ``radius`` covers along ``segment`` (sampled every ``SAMPLE``) is
    known free: the squeeze crosses known ground only."""
    start, end = segment[0], segment[-1]
    steps = max(int(np.ceil(np.linalg.norm(end - start) / SAMPLE)), 1)
    points = start + np.linspace(0.0, 1.0, steps + 1)[:, None] * (end - start)
    rows, cols = cells_of((points[:, None, :] + disc_offsets(radius)[None]).reshape(-1, 2), belief.cells.shape)
    return bool((belief.cells[rows, cols] == FREE).all())
