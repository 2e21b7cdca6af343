"""The tether rule (issue #11): two linked robots with no short known path between them.

Robots can be linked by radio through a wall: the disc's link ignores walls, and a DFS robot
with no admissible candidate may stay put while its parent moves on along the wall's far
side. No chain, gather or retreat holds such a pair (each needs a path within the transit
range), so the pack wedges. ``TETHER`` says when a pair counts as tethered; the pack uses it
to walk back out of a tether (``planner/follow.py``) and, with ``[planner] tether_guard``, the
DFS refuses to stay put into one (``path_short``, ``planner/placement.py``).

The guard keeps every guarantee: it only removes one option of a robot that has no admissible
candidate. Such a robot then tries the rest (inner rings, its parent's path, other parents),
then the start robot's shorter hops, then the draw-in or a hold, outcomes the DFS already had;
safety never relied on staying put, and the liveness rules (the stall counter, goal failures,
``planner/rewind.py``) count a hold like any other flat iteration. What it does not do: it
cannot see a wall that is still unknown, so a link planned in plain sight can still turn out
to run through a wall once the robots arrive; only the retreat and the rewind undo that.
"""

from __future__ import annotations

import numpy as np

from core.types import Point2D
from planner.round import Round

TETHER = 2.0
"""A link counts as tethered when no known path shorter than this many transit ranges joins
its ends: a wall between two linked robots, not a corner the path goes round."""


def path_short(round_: Round, robot: int, point: Point2D, transit_range: float) -> bool:
    """Whether a known path of at most ``TETHER * transit_range`` joins ``robot`` (where it
    stands) to ``point``. No path at all (the robot stands inside an inflated obstacle, where
    the roadmap cannot plan) counts as joined within that straight distance, as in
    ``convoy.path_joined``: that is no evidence of a wall."""
    limit = TETHER * transit_range
    distance = float(round_.distances.to(robot, np.asarray(point, dtype=np.float64)[None])[0][0])
    if np.isinf(distance):
        return bool(np.linalg.norm(round_.positions[robot] - point) <= limit)
    return distance <= limit
