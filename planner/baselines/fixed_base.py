"""The pack tied to a fixed base station (the constraint of the paper's refs [1], [2]).

The paper's pack planner plans for N + 1 robots: the N real ones and an immobile
virtual robot, the base station, at the pack's start centroid, which must stay in
the connection tree. The result is handed to the run loop without the base.

The pack planner cannot pin a robot, so a small subclass does, in its two DFS hooks:

* when the base is the DFS root (Algorithm 1's start robot, or Algorithm 3's
  leader), its assignment is reset to "stay" before the others are placed around it;
* when the DFS reaches the base as a child, it stays if its parent's new position is
  within the link range, else the DFS is stuck (the pack planner's own path);
* decision: a DFS that gets stuck or leaves the whole pack holding is walked again
  from the base, with the base pinned as its root (the tree propagation from the
  base of refs [1], [2]); only if that is stuck too does the pack planner go on to
  its own fallbacks (shorter hops, then holding).

Algorithm 3 follows the paper (``follow = "dfs"``): the convoy moves every robot.
The base is never chosen as Algorithm 3's leader: its distances to frontier goals are
hidden from the goal choice.

Limits, said plainly: the loop's monitor sees only the real robots, so it counts a
step at which they are connected only *through the base* as a violation; and the
trajectory stage keeps only the real robots' tree links, so a robot-to-base link is
guaranteed at the iteration's ends but not checked in transit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.types import Points2D
from planner import pack
from planner.belief import BeliefMap
from planner.config import PackSpec, PlannerConfig
from planner.interface import PackPlan
from planner.round import Stuck

LINK_TOLERANCE = 1e-9
"""Float slack when the base checks its parent's distance [map units]."""


class _HiddenSource:
    """A ``SourceDistances`` whose one source cannot reach anything in ``to_all``."""

    def __init__(self, distances: object, hidden: int) -> None:
        self._distances = distances
        self._hidden = hidden

    def to_all(self, targets: Points2D, sources: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        distance, via = self._distances.to_all(targets, sources)  # type: ignore[attr-defined]
        if sources is None:
            distance = distance.copy()
            distance[self._hidden] = np.inf
        return distance, via

    def __getattr__(self, name: str) -> object:
        return getattr(self._distances, name)


class _PinnedPackPlanner(pack.PackPlanner):
    """The pack planner with robot ``pinned`` held in place."""

    pinned: int = -1

    def _tree_plan(self, round_, root, mode, **debug):
        if root != self.pinned:
            plan = super()._tree_plan(round_, root, mode, **debug)
            if plan is not None and np.any(plan.targets != round_.positions):
                return plan
            # Stuck or holding (usually: the base's parent moved out of its reach): walk from the base.
            round_.reset()
        here = round_.positions[self.pinned]
        round_.assign(self.pinned, here, here[None].copy())
        return super()._tree_plan(round_, self.pinned, mode, **debug)

    def _contract(self, round_, root, mode, **debug):
        # Drawing in toward any other root would move the base toward its parent.
        return super()._contract(round_, self.pinned, mode, **debug)

    def _place(self, round_, robot, parent):
        if robot != self.pinned:
            return super()._place(round_, robot, parent)
        here = round_.positions[robot]
        if np.linalg.norm(here - round_.targets[parent]) > self.link_range + LINK_TOLERANCE:
            raise Stuck
        round_.assign(robot, here, here[None].copy())
        return None

    def _choose_goal(self, round_):
        real = round_.distances
        round_.distances = _HiddenSource(real, self.pinned)
        try:
            return super()._choose_goal(round_)
        finally:
            round_.distances = real


class FixedBasePlanner:
    """The pack planner with a base station fixed at the start centroid.

    Args:
        config: the pack planner's tuning.
        spec: the pack's ranges and robot radius.

    Attributes:
        base: ``(2,)`` the base station, set on the first ``plan`` call [map units].
    """

    name = "fixed-base"

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        # The convoy moves every robot, the base too; the paper's DFS chain can pin it.
        self.inner = _PinnedPackPlanner(replace(config, follow="dfs"), spec)
        self.base: np.ndarray | None = None

    @property
    def link_range(self) -> float:
        """R_c * (1 - margin) [map units]."""
        return self.inner.link_range

    def plan(self, belief: BeliefMap, positions: Points2D) -> PackPlan:
        """Plan for the robots plus the base, then drop the base from the plan."""
        positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        if self.base is None:
            self.base = positions.mean(axis=0)
        count = len(positions)
        self.inner.pinned = count
        plan = self.inner.plan(belief, np.vstack([positions, self.base]))
        if np.any(plan.targets[count] != self.base):
            raise AssertionError(f"the base station moved to {plan.targets[count]}")
        edges = plan.tree_edges
        keep_edges = np.all(edges < count, axis=1)
        keep_candidates = plan.candidate_robot < count
        return PackPlan(
            targets=plan.targets[:count].copy(),
            paths=list(plan.paths[:count]),
            tree_edges=edges[keep_edges].copy(),
            mode=plan.mode,
            termination=plan.termination,
            link_range=plan.link_range,
            start_robot=plan.start_robot if plan.start_robot is not None and plan.start_robot < count else None,
            candidates=plan.candidates[keep_candidates],
            candidate_visibility=plan.candidate_visibility[keep_candidates],
            candidate_metric=plan.candidate_metric[keep_candidates],
            candidate_robot=plan.candidate_robot[keep_candidates],
            candidate_admissible=plan.candidate_admissible[keep_candidates],
            frontier_goal=plan.frontier_goal,
            leader_path=plan.leader_path,
        )
