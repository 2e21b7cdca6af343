"""The working state of one planning call, and small helpers of the pack planner.

``Round`` is what one ``PackPlanner.plan`` call shares between Algorithms 1-3: its
inputs, the maps derived from them, and the answer as it grows robot by robot.

The round's vertices are the robots followed by the network's external nodes
(``node_count`` of them, ``core.nodes``): a node is a vertex of the tree like a robot,
but its target is given: where it stands, or for a moving node where it will be at the
end of the move's horizon (``node_targets``; its path is the straight line there).
``positions`` are where every vertex is *now*, so the connection graph and the tree are
of links that hold now; ``settled`` is where the vertices are when nobody but the nodes
moves.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.polyline import path_length
from core.types import Point2D, Points2D
from planner.belief import BeliefMap
from planner.gain import VisibilityGain
from planner.graph import edge_lengths
from planner.interface import PackPlan
from planner.motion import synchronous_samples
from planner.paths import Roadmap, SourceDistances

PATH_SAMPLE_STEP = 0.5
"""Spacing of the points on the parent's path tried as a last resort [map units]."""

LINK_TOLERANCE = 1e-6
"""Float slack of the tree-link assertion [map units]."""


class Stuck(Exception):
    """A robot has no position that keeps the tree connected; the pack holds."""


@dataclass
class Round:
    """What one ``plan`` call shares: the inputs, their derived maps, and the growing answer.

    ``positions`` (and every per-vertex array) holds the robots, then ``node_count``
    external nodes.
    """

    belief: BeliefMap
    positions: Points2D
    roadmap: Roadmap
    gain: VisibilityGain
    distances: SourceDistances
    targets: Points2D = field(init=False)
    paths: list[Points2D] = field(init=False)
    assigned: npt.NDArray[np.bool_] = field(init=False)
    candidates: list[Points2D] = field(default_factory=list)
    visibility: list[npt.NDArray[np.float64]] = field(default_factory=list)
    metric: list[npt.NDArray[np.float64]] = field(default_factory=list)
    robot: list[npt.NDArray[np.int64]] = field(default_factory=list)
    admissible: list[npt.NDArray[np.bool_]] = field(default_factory=list)
    parent: dict[int, int] = field(default_factory=dict)
    motions: dict[int, Points2D] = field(default_factory=dict)
    following: bool = False
    node_count: int = 0
    node_targets: Points2D | None = None
    union_gain: bool = False
    """Count a candidate's gain only on cells the robots placed so far will not see (``fresh_gain``)."""
    swath_gain: str = "off"
    """With ``union_gain``, not ``"off"``: a placed robot claims what its scans see along its whole path,
    not only where it stops, and Algorithms 1-2 score candidates by that swath (``planner/scoring.py``)."""
    claimed: npt.NDArray[np.bool_] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.reset()

    @property
    def settled(self) -> Points2D:
        """``(V, 2)`` the positions with each moving node at its target: the plan in which no robot moves."""
        if self.node_targets is None:
            return self.positions
        settled = self.positions.copy()
        settled[self.robot_count :] = self.node_targets
        return settled

    def stay_paths(self) -> list[Points2D]:
        """Every vertex's path when no robot moves: one point, or a moving node's line to its target."""
        paths = [position[None].copy() for position in self.positions]
        if self.node_targets is not None:
            for index, target in enumerate(self.node_targets):
                vertex = self.robot_count + index
                if np.any(target != self.positions[vertex]):
                    paths[vertex] = np.stack([self.positions[vertex], target])
        return paths

    @property
    def robot_count(self) -> int:
        """How many vertices are robots (the first ones)."""
        return len(self.positions) - self.node_count

    @property
    def first_node(self) -> int | None:
        """The vertex index of the first external node, or None without nodes."""
        return self.robot_count if self.node_count else None

    def is_node(self, vertex: int) -> bool:
        """True when ``vertex`` is an external node (given, never planned)."""
        return vertex >= self.robot_count

    def reset(self) -> None:
        """Forget every assignment and candidate (before another attempt)."""
        self.targets = self.settled.copy()
        self.paths = self.stay_paths()
        self.assigned = np.zeros(len(self.positions), dtype=bool)
        self.candidates, self.visibility, self.metric, self.robot, self.admissible = [], [], [], [], []
        self.parent, self.motions = {}, {}
        self.claimed = self.gain.claimed() if self.union_gain else None

    def fresh_gain(self, points: Points2D) -> npt.NDArray[np.float64]:
        """``(M,)`` V of ``points`` counting only cells the robots placed so far will not see
        (``union_gain``; otherwise plain V): placing a robot there adds that much to the union."""
        if self.claimed is None:
            return self.gain(points)
        return self.gain.fresh(points, self.claimed)

    def placed_gain(self) -> float:
        """What the robots placed so far will see that is unknown now [sensor discs]: their union
        with ``union_gain``, else the sum of their V."""
        if self.claimed is not None:
            return self.gain.disc_share(int(np.count_nonzero(self.claimed)))
        placed = [r for r in np.flatnonzero(self.assigned).tolist() if not self.is_node(r)]
        return float(self.gain(self.targets[placed]).sum()) if placed else 0.0

    def longest_travel(self) -> float:
        """The longest path of the robots placed so far [map units]: the move takes at least that long."""
        lengths = [path_length(self.paths[r]) for r in np.flatnonzero(self.assigned).tolist() if not self.is_node(r)]
        return max(lengths, default=0.0)

    def record(
        self, robot: int, points: Points2D, visibility: np.ndarray, metric: np.ndarray, admissible: np.ndarray
    ) -> None:
        self.candidates.append(points)
        self.visibility.append(visibility)
        self.metric.append(metric)
        self.robot.append(np.full(len(points), robot, dtype=np.int64))
        self.admissible.append(admissible)

    def best_visibility(self) -> float:
        """The largest V among the admissible candidates recorded so far (0 if none)."""
        if not self.candidates:
            return 0.0
        visibility = np.concatenate(self.visibility)
        return float(visibility[np.concatenate(self.admissible)].max(initial=0.0))

    def assign(self, robot: int, target: Point2D, path: Points2D) -> None:
        self.targets[robot] = target
        self.paths[robot] = path
        self.assigned[robot] = True
        self.motions[robot] = synchronous_samples(path)
        if self.claimed is not None and not self.is_node(robot):
            if self.swath_gain != "off":
                self.gain.claim_path(path, self.claimed)
            else:
                self.gain.claim(target, self.claimed)


def package(
    round_: Round,
    root: int,
    mode: str,
    termination: str | None,
    edges: np.ndarray,
    link_range: float,
    frontier_goal: Point2D | None = None,
    leader_path: Points2D | None = None,
) -> PackPlan:
    """The round's answer as a plan over all its vertices; asserts every tree link is within ``link_range``."""
    lengths = edge_lengths(round_.targets, edges)
    if np.any(lengths > link_range + LINK_TOLERANCE):
        raise AssertionError(f"tree link of {lengths.max():.6g} exceeds the link range {link_range:.6g}")
    has_candidates = bool(round_.candidates)
    return PackPlan(
        targets=round_.targets.copy(),
        paths=list(round_.paths),
        tree_edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2),
        mode=mode,
        termination=termination,
        link_range=float(link_range),
        start_robot=root,
        candidates=np.concatenate(round_.candidates) if has_candidates else np.empty((0, 2)),
        candidate_visibility=np.concatenate(round_.visibility) if has_candidates else np.empty(0),
        candidate_metric=np.concatenate(round_.metric) if has_candidates else np.empty(0),
        candidate_robot=np.concatenate(round_.robot) if has_candidates else np.empty(0, dtype=np.int64),
        candidate_admissible=np.concatenate(round_.admissible) if has_candidates else np.empty(0, dtype=bool),
        frontier_goal=frontier_goal,
        leader_path=leader_path,
    )


def still(plan: PackPlan, positions: Points2D) -> bool:
    """True when no robot of ``plan`` moves."""
    return bool(np.all(np.linalg.norm(plan.targets - positions, axis=1) < 1e-9))


def separated(targets: Points2D, starts: Points2D, spacing: float) -> bool:
    """True when every two targets are at least ``spacing`` apart, or as far as they start if
    that is less (the trajectory stage's own test, which allows 1e-6 of float slack, is laxer)."""
    if len(targets) < 2:
        return True
    first, second = np.triu_indices(len(targets), k=1)
    gap = np.linalg.norm(targets[first] - targets[second], axis=1)
    start = np.linalg.norm(starts[first] - starts[second], axis=1)
    return bool(np.all(gap >= np.minimum(spacing, start) - 1e-9))


def circle(centre: Point2D, radius: float, angles: int) -> Points2D:
    """``(angles, 2)`` points on a circle, the first at 0 deg (the paper's 0, 30, ..., 330 deg)."""
    theta = np.arange(angles) * (2 * np.pi / angles)
    return np.asarray(centre, dtype=np.float64) + radius * np.stack([np.cos(theta), np.sin(theta)], axis=1)


def best(score: np.ndarray, distance: np.ndarray, admissible: np.ndarray) -> int:
    """Index of the admissible entry with the largest score; ties go to the shortest distance."""
    chosen = np.flatnonzero(admissible)
    order = np.lexsort((distance[chosen], -score[chosen]))
    return int(chosen[order[0]])


def samples_near_end(path: Points2D, reach: float) -> Points2D:
    """Points along ``path``, every ``PATH_SAMPLE_STEP``, within ``reach`` of its end, nearest the end last."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    reversed_path = path[::-1]
    lengths = np.linalg.norm(np.diff(reversed_path, axis=0), axis=1)
    arcs = np.arange(PATH_SAMPLE_STEP, min(float(lengths.sum()), reach) + 1e-9, PATH_SAMPLE_STEP)
    if len(arcs) == 0:
        return np.empty((0, 2))
    # point_along for every arc at once, with the same float operations
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    segment = np.minimum(np.searchsorted(cumulative, arcs, side="right") - 1, len(lengths) - 1)
    fraction = (arcs - cumulative[segment]) / np.maximum(lengths[segment], 1e-12)
    points = reversed_path[segment] + fraction[:, None] * (reversed_path[segment + 1] - reversed_path[segment])
    points[arcs >= cumulative[-1]] = reversed_path[-1]
    return points[np.linalg.norm(points - path[-1], axis=1) <= reach]
