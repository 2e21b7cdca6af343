"""The connectivity shield: any targets, projected onto a plan the pack can execute connected.

A learning agent (``packexplore/envs``) asks for one target per robot. The shield turns
that request into a :class:`~planner.interface.PackPlan` with the pack planner's own
admissibility rules (``planner/placement.py``) and hands it to the run loop's trajectory
stage like any planner's plan:

* the tree is a spanning tree of the pack where it stands (``planner.graph.spanning_tree``),
  walked depth first from a root;
* each robot, in that order, takes the admissible candidate **nearest its requested
  target**. Its candidates are the request itself, points on the segment toward it and,
  for a child, the request pulled onto the link-range disc around its parent's new
  position, points on that segment, three rings around the parent (as Algorithm 2's
  circles and their fallback rings) and staying where it is;
* a candidate is admissible as in the DFS: inside the map and clear of the inflated known
  obstacles, reachable on the known map, ``min_separation`` from every target placed so
  far, within the link range of the parent's new position and in plain sight of it, and
  *trackable*: the synchronous schedule along its path keeps the parent link within the
  transit range (and linked under the comm model) and the separation from every robot
  already placed (``planner/motion.py``);
* every robot is tried as the root; the walk that moves the request least (summed over
  the robots) wins. If no root places every robot, the pack holds.

So the projection is greedy, robot by robot on a finite candidate set: it is the nearest
admissible plan of that search, not the exact Euclidean projection of the joint request.

**Safety, whatever the request.** Every tree link of a shielded plan is within the link
range at the targets (or, for a hold, as long as it is now), and its synchronous motion
keeps each link within the transit range and under the comm model, so the trajectory
stage's synchronous fallback is always valid. Whatever the stage returns is checked by
``trajopt.check_trajectory`` before the run loop executes it, and the execution guard's
margin budget (``sim/loop.py``) keeps every link within R_c on the physics positions.
A request can therefore only change *where* the connected pack goes, never whether it
stays connected; the connectivity monitor checks that on the physics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.types import Point2D, Points2D
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.graph import edge_lengths, spanning_tree, tree_edges
from planner.interface import PackPlan
from planner.motion import motion_admissible, synchronous_samples
from planner.paths import Roadmap, RoadmapCache, SourceDistances
from planner.spec import PackSpec, Ranges

SEGMENT_FRACTIONS = (1.0, 0.75, 0.5, 0.25)
"""Points tried on the segment toward a request, as fractions of its length."""

RING_FRACTIONS = (1.0, 2.0 / 3.0, 1.0 / 3.0)
"""Radii of the rings tried around a parent's new position [fraction of the link range]."""

LINK_TOLERANCE = 1e-9
"""Float slack of the link-range test [map units]."""


@dataclass(frozen=True)
class Shielded:
    """The shield's answer to one request.

    Attributes:
        plan: what the trajectory stage gets; ``plan.targets`` are the admitted targets.
        requested: ``(N, 2)`` the requested targets [map units].
        held: no root placed every robot, so the pack holds where it stands.
    """

    plan: PackPlan
    requested: Points2D
    held: bool

    @property
    def shift(self) -> npt.NDArray[np.float64]:
        """``(N,)`` how far the shield moved each robot's target [map units]; 0 where it passed."""
        return np.linalg.norm(self.plan.targets - self.requested, axis=1)


class Shield:
    """Projects requested targets onto executable, connected plans (module docstring).

    Args:
        config: the planner tuning whose margins and clearance the pack keeps (already
            through ``planner.spec.physical_margins``, as the run loop's).
        spec: the pack's ranges and robot radius.
    """

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        self.ranges = Ranges.of(config, spec)
        self.comm_model = spec.model()
        self.angles = config.angles
        self._roadmaps = RoadmapCache(self.ranges.inflation, spec.robot_radius, config.simplify_tolerance,
                                      config.outline == "traced")  # fmt: skip

    def project(self, belief: BeliefMap, positions: Points2D, requested: Points2D) -> Shielded:
        """The plan nearest ``requested`` that the pack can execute connected.

        Args:
            belief: what the pack knows.
            positions: ``(N, 2)`` where the robots stand [map units].
            requested: ``(N, 2)`` one target per robot [map units]; a row with a non-finite
                value asks its robot to stay.
        """
        positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        requested = np.array(requested, dtype=np.float64).reshape(positions.shape)
        stay = ~np.isfinite(requested).all(axis=1)
        requested[stay] = positions[stay]
        roadmap = self._roadmaps(belief)
        distances = roadmap.distances_from(positions)
        best: PackPlan | None = None
        best_shift = np.inf
        for root in range(len(positions)):
            plan = self._walk(roadmap, distances, positions, requested, root, best_shift)
            if plan is None:
                continue
            shift = float(np.linalg.norm(plan.targets - requested, axis=1).sum())
            if shift < best_shift - 1e-9:
                best, best_shift = plan, shift
            if shift <= 1e-9:
                break  # the request passes unchanged
        if best is None:
            return Shielded(self.hold(positions), requested, held=True)
        return Shielded(best, requested, held=False)

    def hold(self, positions: Points2D) -> PackPlan:
        """Every robot stays; the tree's links stay as long as they are."""
        order, parent = spanning_tree(positions, 0, self.ranges.link_range, self.comm_model)
        edges = tree_edges(order, parent)
        longest = float(edge_lengths(positions, edges).max(initial=0.0))
        return PackPlan(
            targets=positions.copy(), paths=[p[None].copy() for p in positions], tree_edges=edges, mode="dfs",
            termination=None, link_range=max(self.ranges.link_range, longest), start_robot=0,
        )  # fmt: skip

    # ---- one walk ----

    def _walk(
        self, roadmap: Roadmap, distances: SourceDistances, positions: Points2D, requested: Points2D, root: int,
        bound: float = np.inf,
    ) -> PackPlan | None:
        """Place every robot, depth first from ``root``, at its nearest admissible candidate.

        Returns None when a robot has no admissible candidate, or as soon as the shift so far
        reaches ``bound`` (a better walk is known; each robot's choice does not depend on
        the bound, and the shift only grows, so this changes no answer).
        """
        link_range = self.ranges.link_range
        order, parent = spanning_tree(positions, root, link_range, self.comm_model)
        targets = positions.copy()
        paths = [p[None].copy() for p in positions]
        motions: dict[int, Points2D] = {}
        shift = 0.0
        for robot in (int(r) for r in order):
            up = int(parent[robot])
            centre = targets[up] if up >= 0 else None
            placed = [motions[j] for j in motions]
            chosen = self._nearest(roadmap, distances, robot, positions[robot], requested[robot], centre,
                                   motions.get(up), placed, targets[list(motions)])  # fmt: skip
            if chosen is None:
                return None
            targets[robot], paths[robot] = chosen[-1], chosen
            motions[robot] = synchronous_samples(chosen)
            shift += float(np.linalg.norm(chosen[-1] - requested[robot]))
            if shift >= bound - 1e-9:
                return None
        return PackPlan(
            targets=targets, paths=paths, tree_edges=tree_edges(order, parent), mode="dfs", termination=None,
            link_range=link_range, start_robot=root,
        )  # fmt: skip

    def _candidates(self, here: Point2D, request: Point2D, centre: Point2D | None) -> Points2D:
        """``(M, 2)`` the points one robot may take, before any admissibility test."""
        fractions = np.asarray(SEGMENT_FRACTIONS)[:, None]
        if centre is None:
            return np.vstack([request[None], here + fractions * (request - here), here[None]])
        link_range = self.ranges.link_range
        offset = request - centre
        reach = float(np.linalg.norm(offset))
        pulled = centre + offset * min(1.0, link_range / reach) if reach > 0 else centre
        theta = np.arange(self.angles) * (2 * np.pi / self.angles)
        unit = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        rings = [centre + link_range * f * unit for f in RING_FRACTIONS]
        return np.vstack([request[None], centre + fractions * (pulled - centre), *rings, here[None]])

    def _nearest(
        self,
        roadmap: Roadmap,
        distances: SourceDistances,
        robot: int,
        here: Point2D,
        request: Point2D,
        centre: Point2D | None,
        parent_motion: Points2D | None,
        placed: list[Points2D],
        taken: Points2D,
    ) -> Points2D | None:
        """The path to the admissible candidate nearest ``request`` (ties: the shorter path), or None."""
        ranges = self.ranges
        points = self._candidates(here, request, centre)
        stay = np.all(points == here, axis=1)
        distance, via = distances.to(robot, points)
        ok = stay | (roadmap.is_clear(points) & np.isfinite(distance))
        if len(taken):
            ok &= np.all(np.linalg.norm(points[:, None] - taken[None], axis=2) >= ranges.min_separation, axis=1)
        if centre is not None:
            ok &= np.linalg.norm(points - centre, axis=1) <= ranges.link_range + LINK_TOLERANCE
            anchor = roadmap.escape(np.asarray(centre, dtype=np.float64)[None])
            ok &= stay | roadmap.segments_clear(np.repeat(anchor, len(points), axis=0), points)
        shift = np.linalg.norm(points - request, axis=1)
        for index in np.lexsort((np.where(stay, 0.0, distance), shift)):
            if not ok[index]:
                continue
            path = here[None].copy() if stay[index] else distances.path(robot, points[index], int(via[index]))
            if motion_admissible(synchronous_samples(path), parent_motion, placed, ranges.transit_range,
                                 ranges.min_separation, self.comm_model):  # fmt: skip
                return path
        return None
