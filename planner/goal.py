"""Algorithm 3's frontier goal (paper section II-E): choosing it, keeping it, dropping it.

Decision: the goal and its robot are the (robot, frontier goal) pair with the largest
metric gain over all robots, not a fixed "robot 1". An external node (a base station)
is never chosen as the leader: it cannot move toward a goal.

A goal is kept until it is explored, reached or failed. It is dropped when its
neighbourhood stops being frontier (explored on the way), and counted as a failed
attempt when the leader reaches it and the frontier is still there, when it becomes
unreachable, or when the leader's remaining distance has not shrunk for
``stall_iterations`` iterations. ``blacklist_after`` failures blacklist it. When every
reachable goal is blacklisted the blacklist is cleared once per change of the map;
failing again on an unchanged map exhausts the goals (``"every reachable frontier failed"``).

**Scrap goals** (``scrap_goals``, issue #11; on by default, off in ``pack-paper``). A goal whose V is
below ``scrap_gain`` of a sensor disc (a corner of a searched room, a sliver behind a door) is chosen
only when no allowed reachable goal sees that much. Why: V / d prices travel per map unit, so a
sliver 10 units off (V 0.04, about 12 cells at R_s 10) beats a frontier with V 0.6 that is 270 units
away, and a pack of two with a short sensor spent one iteration per sliver (traced on soak 11's office
7564: iterations 278-291 visit six slivers, 12-70 cells each, before the big frontier). Since the dash
goes to the goal in one convoy move (``planner/dash.py``) a far trip costs about one iteration, which
is what the soak's iteration budget counts; the scrap rule (``PackPlanner._scraps``) already stops the
DFS from hopping for so little, and this is the same bound on Algorithm 3. Among the goals kept the
order is V / d as before, and the slivers are still visited once nothing richer is left. It changes
only which goal is chosen, never a move's checks (safety unchanged); every chosen goal still ends
as explored, failed or blacklisted, and the set chosen from is never empty when the old one was not,
so "done" comes exactly when it did. Not with external nodes: there the pack only chains (no dash),
and a far trip costs a hop per iteration again (as for the scrap rule).
"""

from __future__ import annotations

import numpy as np

from core.types import Point2D
from planner.config import PlannerConfig
from planner.frontier import Blacklist, frontier_goals
from planner.gain import metric_gain
from planner.round import Round, best
from planner.scoring import spreads
from planner.spec import PackSpec

GOAL_REACHED = 1.0
"""The leader has reached its frontier goal within this distance [map units]."""

GOAL_FRONTIER_RADIUS = 2
"""A goal still counts as frontier while a frontier cell lies this close [cells]."""

PROGRESS = 0.5
"""The leader progresses when its remaining distance shrinks by this much [map units]."""


class FrontierGoal:
    """The pack's current frontier goal and its leader, kept between planning calls.

    Args:
        config: tuning (``blacklist_after``, ``stall_iterations``, ``min_frontier_cells``).
        spec: the pack's sensing range (the goals' spacing and the blacklist radius).

    Attributes:
        point: ``(2,)`` the goal, or None when the pack has none [map units].
        leader: the robot that leads the pack to it.
        best: the leader's shortest remaining distance so far [map units].
        stall: iterations since that distance last shrank by ``PROGRESS``.
        exhausted: every reachable goal failed again on an unchanged map.
        failed: the last goal given up was failed (not explored); the DFS then does not
            take over again before another goal was tried (no dfs/frontier flapping).
    """

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        self.config = config
        self.spec = spec
        self.blacklist = Blacklist(radius=spec.sensing_range / 4, limit=config.blacklist_after)
        self.point: Point2D | None = None
        self.leader = 0
        self.best = np.inf
        self.stall = 0
        self.exhausted = False
        self.failed = False
        self._forgiven_at: int | None = None  # known cells when the blacklist was last cleared

    def choose(self, round_: Round, known: int | None) -> bool:
        """Pick the (robot, frontier goal) pair with the largest metric gain; False if none is reachable.

        Args:
            round_: this call's round; the choice is recorded as its candidates.
            known: how many cells the belief knows now (when the blacklist may be cleared).
        """
        goals = frontier_goals(round_.belief, round_.roadmap, self.spec.sensing_range, self.config.min_frontier_cells)
        points = goals.points
        if len(points) == 0:
            return False
        visibility = round_.gain(points)
        distance, _ = round_.distances.to_all(points)  # (N, G)
        if round_.node_count:
            distance[round_.robot_count :] = np.inf  # an external node never leads
        metric = metric_gain(visibility[None, :], distance)
        reachable = np.isfinite(distance)
        if not reachable.any():
            return False  # the one honest "no reachable frontier": none is reachable at all
        allowed = reachable & self.blacklist.allowed(points)[None, :]
        if allowed.any():
            reachable = allowed
        elif known != self._forgiven_at:
            # every reachable goal failed before; the map has changed since, so try them again
            self.blacklist = Blacklist(radius=self.blacklist.radius, limit=self.blacklist.limit)
            self._forgiven_at = known
        else:
            self.exhausted = True  # failed again on an unchanged map: say so, not "no reachable"
            return False
        if self.config.scrap_goals and self.config.scrap_gain > 0 and spreads(round_):
            rich = reachable & (visibility >= self.config.scrap_gain)[None, :]
            if rich.any():  # a goal that sees a scrap is one only when no other is left (module docstring)
                reachable = rich
        flat = best(metric.ravel(), distance.ravel(), reachable.ravel())
        leader, goal = np.unravel_index(flat, distance.shape)
        self.leader, self.point = int(leader), points[goal].copy()
        self.best, self.stall = float(distance[leader, goal]), 0
        self.failed = False
        round_.record(self.leader, points, visibility, metric[leader], reachable[leader])
        return True

    def best_rate(self, round_: Round) -> float:
        """The largest metric gain V / d of any allowed (robot, frontier goal) pair [1 / map unit]:
        what travelling to the best frontier earns per unit of travel (0 if none is reachable)."""
        goals = frontier_goals(round_.belief, round_.roadmap, self.spec.sensing_range, self.config.min_frontier_cells)
        if len(goals.points) == 0:
            return 0.0
        distance, _ = round_.distances.to_all(goals.points)  # (N, G)
        distance[round_.robot_count :] = np.inf  # an external node never leads
        metric = metric_gain(round_.gain(goals.points)[None, :], distance)
        return float(metric[:, self.blacklist.allowed(goals.points)].max(initial=0.0))

    def review(self, round_: Round) -> None:
        """Drop the goal when it is explored, reached, unreachable or stalled."""
        assert self.point is not None
        remaining = float(round_.distances.to(self.leader, self.point)[0][0])
        rows, cols = np.floor(self.point[::-1]).astype(int)
        near = round_.belief.frontier_mask()[
            max(rows - GOAL_FRONTIER_RADIUS, 0) : rows + GOAL_FRONTIER_RADIUS + 1,
            max(cols - GOAL_FRONTIER_RADIUS, 0) : cols + GOAL_FRONTIER_RADIUS + 1,
        ]
        if not near.any():
            self.point, self.failed = None, False  # explored on the way: a success
            return
        if remaining < self.best - PROGRESS:
            self.best, self.stall = remaining, 0
        else:
            self.stall += 1
        failed = remaining <= GOAL_REACHED or not np.isfinite(remaining) or self.stall >= self.config.stall_iterations
        if failed:
            self.fail()

    def fail(self) -> None:
        """Count one failed attempt at the goal and give it up (the planner then chooses again)."""
        assert self.point is not None
        self.blacklist.fail(self.point)
        self.point, self.failed = None, True
