"""Which candidate targets Algorithm 2 may assign (``planner/placement.py``): the tests that
do not depend on the score.

Admissible candidates are inside the map, clear of the inflated known obstacles,
``2 * radius + clearance`` from the targets already assigned (:func:`spaced`), and reachable.
Decision: they must also be in plain sight of their circle's centre (the parent's new position,
or the start robot's current one) on the known map (:func:`in_sight`). Unknown space is
optimistic, and the unknown inside an obstacle whose near face the pack has seen looks like a
perfect all-unknown disc; without this rule the pack keeps aiming into obstacle interiors
round the back. It also keeps each planned radio link out of known obstacles.

A candidate must also be *trackable* (:func:`trackable`, ``planner/motion.py``): under the synchronous
schedule along its path (the trajectory stage's fallback) the robot stays within the
transit range R_c * (1 - transit_margin) of its parent's motion and keeps the spacing
from every robot already placed. With straight paths that is the paper's convexity argument plus no crossing;
with detours it is what keeps a detour from pulling a link apart. The spacing is tested exactly
(``motion.spaced_exactly``) wherever the 64 samples leave room for a dip between two of them: a pair
standing at the spacing may not close in at all, and a plan the trajectory stage cuts at t = 0 looks
like motion to the planner, so none of its ways out of a hold (unstick, retreat, fallback) is taken.
A draw-in robot's path keeps the spacing from the robots still to be placed where they stand
(they may have to stay), for the same reason.

With ``exact_spacing`` (opt-in, issue #11) the spacing from robots that stand within it is
tested exactly as well (``motion.exact_spacing``): two robots that close may not close in at
all, which the trajectory stage checks in closed form, so a dip between the samples, or a
draw-in robot that stays in another's way, would leave the stage nothing to carry out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.comm import CommModel
from core.types import Point2D, Points2D
from planner.motion import admissible_motions, exact_spacing, spaced_exactly, synchronous_samples_of
from planner.round import Round


def trackable(
    round_: Round,
    robot: int,
    paths: list[Points2D],
    transit_range: float,
    min_separation: float,
    comm_model: CommModel,
    exact: bool,
    strict: bool = True,
    waiting: Sequence[int] = (),
) -> npt.NDArray[np.bool_]:
    """``(M,)`` whether the synchronous schedule along each of ``paths`` keeps ``robot``'s parent
    link within ``transit_range`` (and, when ``strict``, its ``min_separation`` from every robot
    already placed, and from the ``waiting`` robots where they stand), in one batch; ``exact``:
    ``[planner] exact_spacing``."""
    parent = round_.parent.get(robot)
    placed_robots = [j for j in np.flatnonzero(round_.assigned).tolist() if j != robot] if strict else []
    placed = [round_.motions[j] for j in placed_robots]
    motions = synchronous_samples_of(paths)
    ok = admissible_motions(
        motions,
        round_.motions[parent] if parent is not None else None,
        placed,
        transit_range,
        min_separation,
        comm_model,
    )
    if placed and ok.any():  # the spacing exactly where the samples could miss a dip (motion.spacing_kept)
        ok &= spaced_exactly(paths, motions, [round_.paths[j] for j in placed_robots], placed, ok, min_separation)
    if strict and exact:  # issue #11's zero-prefix wedge (``motion.exact_spacing``)
        placed_paths = {j: round_.paths[j] for j in np.flatnonzero(round_.assigned).tolist()}
        ok &= exact_spacing(round_.positions, placed_paths, robot, paths, waiting, min_separation)
    return ok


def in_sight(round_: Round, anchor: Point2D, points: Points2D) -> npt.NDArray[np.bool_]:
    """``(M,)`` True where the straight segment anchor -> point misses the inflated known obstacles."""
    start = round_.roadmap.escape(np.asarray(anchor, dtype=np.float64)[None])
    return round_.roadmap.segments_clear(np.repeat(start, len(points), axis=0), points)


def spaced(round_: Round, points: Points2D, min_separation: float) -> npt.NDArray[np.bool_]:
    """``(M,)`` True where a point keeps ``min_separation`` from every target assigned so far."""
    taken = round_.targets[round_.assigned]
    if len(taken) == 0:
        return np.ones(len(points), dtype=bool)
    gaps = np.linalg.norm(points[:, None, :] - taken[None], axis=2)
    return np.all(gaps >= min_separation, axis=1)
