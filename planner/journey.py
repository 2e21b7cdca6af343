"""A journey that gets closer is no stall: the fallback's flat window waits for it (issue #11).

``Rewind`` (``planner/rewind.py``) starts when the known cells have grown by less than ``growth``
over K = ``rewind_after`` iterations. On a long journey to a far frontier goal (Algorithm 3's
chain, one hop an iteration over known ground) the map is flat by nature, so the window fired in
the middle of journeys that got a hop closer every iteration, and the fallback convoyed the
pack to the frontier goal *nearest* to it, which is not the loop's goal: afterwards the loop chose
its far goal again and travelled back (soak 11's maze 487², map 2171, N 9: at iteration 261 the
leader was 209 units from its goal; the fallback's convoy to a goal off the way took it to 401,
and about 13 iterations were lost; the same happened at 238). On maze 481², map 3712, N 13, a
journey of 1114 units was cut twice, and the fallback then wedged the run (a convoy step and the
rewind step that undid it, from iteration 176 to 300, at 0.813); with the rule it reaches 90 %.

**The rule (``spare_journeys``, the default; the fallback is off in ``pack-paper``).** An
iteration in which the loop's frontier goal is nearer to the pack (the least known-path distance
of any robot to it) than it has been at any iteration before, on a map whose known cells have not
changed since that record was set, by at least a quarter of the hop (``PROGRESS``), *progresses*;
a progressing iteration restarts the flat window, as growth does. The first time a goal is seen
on a map only sets its record.

**Why the fallback still starts whenever the loop is stuck.** On a map that does not change each
goal's record only falls, by at least ``PROGRESS`` each time, from a finite path distance, so it
falls finitely often; a map of finitely many cells changes finitely often, and a flat map has
finitely many goals. So the progressing iterations are finitely many, and after the last one
the window counts to K exactly as before. Hop-and-retreat cycles set no record (the pack
returns to where it was, not nearer than ever), so they are left to the window and the cycle
rule (``planner/cycles.py``) as before. The rule only ever delays a start of the fallback, never
moves a robot: safety is the loop's, unchanged.
"""

from __future__ import annotations

import numpy as np

from core.types import Point2D
from planner.round import Round

PROGRESS = 0.25
"""A journey progresses when its goal gets this fraction of the hop nearer than ever before."""


class Journeys:
    """The least distance of the pack to each frontier goal of the loop, on the map of now.

    Args:
        step: the hop (``step_radius``) [map units].
    """

    def __init__(self, step: float) -> None:
        self.step = step
        self._best: dict[tuple[float, float], float] = {}
        self._known = -1  # known cells when the records were set

    def progressed(self, round_: Round, goal: Point2D | None, known: int) -> bool:
        """True when ``goal`` (the loop's, or None) is nearer to the pack than ever on this map."""
        if known != self._known:
            self._best, self._known = {}, known
        if goal is None:
            return False
        distance, _ = round_.distances.to_all(np.asarray(goal, dtype=np.float64).reshape(1, 2))
        nearest = float(distance[: round_.robot_count, 0].min(initial=np.inf))
        if not np.isfinite(nearest):
            return False
        key = (round(float(goal[0]), 3), round(float(goal[1]), 3))
        best = self._best.get(key)
        if best is None or nearest < best - PROGRESS * self.step:
            self._best[key] = nearest
            return best is not None
        return False
