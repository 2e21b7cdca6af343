"""Honest termination (issue #11 item 3): "no reachable frontier" only when no frontier is reachable.

The roadmap inflates the known obstacles with mitred corners (``planner.outline.MITRE_LIMIT``): a
square corner keeps its full mitre, which reaches sqrt(2) times the inflation along the corner's
bisector. Two wall ends that face each other diagonally across a gap the round footprint passes
(their distance above twice the inflation) can then have overlapping mitres: the gap is closed on
the roadmap, every frontier beyond it has an infinite distance, and Algorithm 3 ends the run with
"no reachable frontier" while the footprint could still go there (draw 258 of
``tests/planner/test_radio_liveness.py``, traced: two robots at the foot of a wall whose upper end
faces the lower end of the next wall diagonally, 12 cells apart at an inflation of 5; the unseen
room beyond it, 391 cells, stayed unseen).

A bevelled outline (``BEVEL``: each corner cut by the line tangent to the round buffer) does not
close such a gap, but costs the planning iteration about 10 % (README, "Benchmarks"), so the
roadmap keeps its mitres while it plans. The claim is verified where it is made: before the
planner says "no reachable frontier" it rebuilds the roadmap with bevelled corners and asks again
whether any frontier goal is reachable from a robot. Only if none is does the claim stand. If one
is, the planner's roadmap is bevelled for the rest of the run (``RoadmapCache.bevel``) and the call
plans again on it, so Algorithm 3 routes the pack there through every check it always passes.

Safety: the bevelled outline still contains every point within the inflation of a known occupied
cell (the cut is tangent to the round buffer), so every path on it keeps the same clearance; the
moves, links and trajectories are checked exactly as on the mitred roadmap. Cost: nothing while a
frontier is reachable (the check runs only where the run would end); afterwards the bevel's.
Liveness: the switch happens at most once per run, and a bevelled roadmap ends in a target, a
blacklist ("every reachable frontier failed") or an honest "no reachable frontier", as before.
Why sticky: going back to mitres would close the gap again under a pack on its way through it, and
its goal would fail as unreachable.
"""

from __future__ import annotations

import numpy as np

from core.types import Points2D
from planner.belief import BeliefMap
from planner.frontier import frontier_goals
from planner.outline import BEVEL
from planner.paths import RoadmapCache


def bevel_reaches(
    cache: RoadmapCache, belief: BeliefMap, robots: Points2D, sensing_range: float, min_cells: int
) -> bool:
    """True when the cache's roadmap is mitred and, bevelled, reaches a frontier goal from one of ``robots``.

    The goals are ``frontier_goals``' on the bevelled roadmap (its clear cells), as
    ``FrontierGoal.choose`` picks them, whatever the blacklist says (``choose`` claims "no
    reachable frontier" only when no goal is reachable at all).
    """
    if cache.mitre_limit <= BEVEL:
        return False
    roadmap = cache.build(belief, BEVEL)
    goals = frontier_goals(belief, roadmap, sensing_range, min_cells)
    if len(goals.points) == 0:
        return False
    distance, _ = roadmap.distances_from(robots).to_all(goals.points)
    return bool(np.isfinite(distance).any())
