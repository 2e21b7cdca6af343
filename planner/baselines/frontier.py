"""Coordinated greedy frontier assignment, without the communication constraint.

Burgard et al. (2005), "Coordinated multi-robot exploration", as explore_lite does it
for one robot: every iteration each robot is given a frontier goal by a greedy
assignment over (robot, goal) pairs that maximises ``utility - beta * distance``, the
distance being the shortest path on the known map. After each pick, the utility of
the goals near the picked one is discounted by ``1 - d / R_s`` (Burgard's P(d)), so
the next robot prefers a goal the first one will not already see.

Decision: each robot moves at most ``step_radius`` (R_c by default, the pack planner's step)
along its path per iteration, so iterations stay comparable with the pack planner's
and goals are re-assigned as the map grows, as explore_lite re-plans every cycle.

The plan has no tree edges and an unbounded link range: the pack may disconnect,
and the run loop's monitor counts the physics steps at which it is (it reports,
it does not prevent). So the comm model does not matter to this planner: under a
wall-aware one (issue 15) it plans the same, and only the monitor's count changes.
Goals whose frontier survives ``stall_iterations`` iterations without coverage growing
count as failed attempts and are blacklisted after ``blacklist_after``; when no
reachable goal is left the planner is done.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from core.nodes import ExternalNode
from core.polyline import point_along
from core.types import Points2D
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.frontier import Blacklist, frontier_goals
from planner.interface import NO_REACHABLE_FRONTIER, PackPlan
from planner.paths import Roadmap, RoadmapCache
from planner.spec import PackSpec, Ranges

DISTANCE_WEIGHT = 0.01
"""beta: utility lost per map unit of travel (one goal's full utility per 100 units) [1 / map unit]."""

UNCONSTRAINED = 1e9
"""The plan's link range: no link is kept [map units]."""

SHORTER_HOPS = (2.0 / 3.0, 1.0 / 3.0, 0.0)
"""Fractions of the hop tried when a robot's hop ends too close to another robot's target."""


class FrontierPlanner:
    """Greedy utility-minus-distance frontier assignment, robots free to separate.

    Args:
        config: the scenario's planner tuning (``step_radius``, ``clearance``,
            ``min_frontier_cells``, ``stall_iterations``, ``blacklist_after``).
        spec: the pack's ranges and robot radius.
        distance_weight: beta [1 / map unit].
    """

    name = "frontier"

    def __init__(self, config: PlannerConfig, spec: PackSpec, distance_weight: float = DISTANCE_WEIGHT) -> None:
        self.config = config
        self.spec = spec
        self.distance_weight = float(distance_weight)
        self.blacklist = Blacklist(radius=spec.sensing_range / 4, limit=config.blacklist_after)
        self.ranges = Ranges.of(config, spec)
        self._roadmaps = RoadmapCache(self.ranges.inflation, spec.robot_radius, config.simplify_tolerance,
                                      config.outline == "traced")  # fmt: skip
        self._last_known: int | None = None
        self._stall = 0

    def roadmap(self, belief: BeliefMap) -> Roadmap:
        """The roadmap of the known obstacles, rebuilt only when they change."""
        return self._roadmaps(belief)

    def plan(
        self, belief: BeliefMap, positions: Points2D, external_nodes: Sequence[ExternalNode] = ()
    ) -> PackPlan:
        """Assign goals greedily and hop every robot toward its own.

        ``external_nodes`` are ignored: this baseline keeps no link, to a node or a robot.
        """
        positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        count = len(positions)
        roadmap = self.roadmap(belief)
        goals = frontier_goals(belief, roadmap, self.spec.sensing_range, self.config.min_frontier_cells).points
        goals = goals[self.blacklist.allowed(goals)]
        distances = roadmap.distances_from(positions)
        distance, via = distances.to_all(goals)  # (N, G)
        if len(goals) == 0 or not np.isfinite(distance).any():
            return self._package(positions, [p[None].copy() for p in positions], "done", NO_REACHABLE_FRONTIER, goals)
        assignment = self._assign(goals, distance)
        self._count_stall(belief, goals, assignment)
        targets = positions.copy()
        paths = [p[None].copy() for p in positions]
        taken: list[np.ndarray] = []
        for robot in range(count):
            goal = assignment[robot]
            if goal >= 0:
                route = distances.path(robot, goals[goal], int(via[robot, goal]))
                targets[robot], paths[robot] = self._spaced_hop(route, taken)
            taken.append(targets[robot])
        return self._package(targets, paths, "frontier", None, goals)

    def _assign(self, goals: Points2D, distance: np.ndarray) -> np.ndarray:
        """``(N,)`` goal index per robot (-1 for none): Burgard's greedy with discounting."""
        count = distance.shape[0]
        utility = np.ones(len(goals))
        assignment = np.full(count, -1, dtype=np.intp)
        free = np.ones(count, dtype=bool)
        reachable = np.isfinite(distance)
        for _ in range(count):
            score = np.where(reachable & free[:, None], utility[None, :] - self.distance_weight * distance, -np.inf)
            if not np.isfinite(score).any():
                break
            robot, goal = np.unravel_index(int(np.argmax(score)), score.shape)
            assignment[robot] = goal
            free[robot] = False
            near = np.linalg.norm(goals - goals[goal], axis=1)
            utility -= np.clip(1.0 - near / self.spec.sensing_range, 0.0, 1.0)
        return assignment

    def _spaced_hop(self, route: Points2D, taken: list[np.ndarray]) -> tuple[np.ndarray, Points2D]:
        """The hop along ``route``, shortened until it keeps the minimum separation from the targets taken."""
        for fraction in (1.0, *SHORTER_HOPS):
            point, path = point_along(route, self.ranges.step_radius * fraction)
            if all(np.linalg.norm(point - other) >= self.ranges.min_separation for other in taken) or fraction == 0.0:
                return point, path if len(path) > 1 and np.any(path[-1] != path[0]) else path[:1].copy()
        raise AssertionError("unreachable")

    def _count_stall(self, belief: BeliefMap, goals: Points2D, assignment: np.ndarray) -> None:
        """Fail the assigned goals when coverage has not grown for ``stall_iterations`` iterations."""
        known = int(np.count_nonzero(belief.known))
        self._stall = 0 if self._last_known is None or known > self._last_known else self._stall + 1
        self._last_known = known
        if self._stall >= self.config.stall_iterations:
            for goal in set(int(g) for g in assignment if g >= 0):
                self.blacklist.fail(goals[goal])
            self._stall = 0

    def _package(
        self, targets: Points2D, paths: list[Points2D], mode: str, termination: str | None, goals: Points2D
    ) -> PackPlan:
        return PackPlan(
            targets=targets.copy(),
            paths=paths,
            tree_edges=np.empty((0, 2), dtype=np.int64),
            mode=mode,
            termination=termination,
            link_range=UNCONSTRAINED,
            candidates=np.asarray(goals, dtype=np.float64).reshape(-1, 2),
        )
