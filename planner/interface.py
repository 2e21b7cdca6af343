"""The planner seam: what every planner (the paper's pack planner, later baselines)
takes and returns, and the registry the run loop picks them from.

The run loop calls ``plan`` once per iteration with the current belief, the robot
positions and the network's external nodes (``core.nodes.ExternalNode``: a base station,
fixed or on a known schedule; none in an ordinary run), hands ``paths`` and
``tree_edges`` to the trajectory stage (which times the paths so that every tree link
stays within ``link_range``), tracks them, senses, and repeats. The debug fields say
why each choice was made; only the recorder logs them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
import numpy.typing as npt

from core.nodes import ExternalNode, node_positions
from core.types import Edges, Point2D, Points2D
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.spec import PackSpec

MODES = ("dfs", "frontier", "done")
NO_REACHABLE_FRONTIER = "no reachable frontier"
"""No frontier goal is reachable by a robot's footprint on the known map."""
FRONTIER_FAILED = "every reachable frontier failed"
"""Frontier goals are reachable, but each failed ``blacklist_after`` times, and failed again
after the blacklist was cleared without the map changing in between."""


@dataclass(frozen=True)
class PackPlan:
    """One planning iteration's answer.

    Attributes:
        targets: ``(N, 2)`` where each robot goes [map units].
        paths: one ``(K_i, 2)`` polyline per robot from its current position to its
            target, clear of the inflated known obstacles; a robot that stays has a
            one-row path [map units].
        tree_edges: ``(E, 2)`` parent -> child robot indices; a spanning tree of the pack,
            or with external nodes, the pack's part of the tree that spans pack and nodes.
        mode: ``"dfs"`` (Algorithms 1-2), ``"frontier"`` (Algorithm 3) or ``"done"``.
        termination: why the planner has nothing left to do (``NO_REACHABLE_FRONTIER`` or
            ``FRONTIER_FAILED``), else None.
        link_range: every tree link is at most this long at the targets [map units]:
            R_c * (1 - margin), unless the pack had drifted further apart and the planner
            held it in place. At the current positions the tree's links are within this
            too when the robots stand where the previous plan put them, and within R_c
            whenever the pack is connected, so straight synchronous moves keep every link
            within max(link at start, link_range) by convexity.
        start_robot: the DFS root: Algorithm 1's start robot, or Algorithm 3's leader; None
            when the tree was rooted at an external node.
        candidates: ``(M, 2)`` every candidate point evaluated [map units].
        candidate_visibility: ``(M,)`` visibility gain V of each candidate.
        candidate_metric: ``(M,)`` metric gain M = V / d of each (V for the start robot's).
        candidate_robot: ``(M,)`` the robot each candidate was evaluated for.
        candidate_admissible: ``(M,)`` True where the candidate could be chosen (in the
            map, clear of inflated obstacles and of other targets, reachable).
        frontier_goal: ``(2,)`` Algorithm 3's goal, or None [map units].
        leader_path: ``(K, 2)`` the leader's whole shortest path to the frontier goal,
            or None [map units].
        external_edges: ``(F, 2)`` parent -> child links of the tree that touch an
            external node, as vertex indices (robots ``0..N-1``, then node ``k`` as ``N + k``);
            with ``tree_edges`` they span the robots and every node, each link within
            ``link_range`` at the targets (a node stands at its given position). Empty
            without external nodes.
        min_separation: the least gap between two targets the move asks for when it is below
            ``Ranges.min_separation``: a walk back of the liveness fallback to a configuration
            the pack stood in with a pair that close (tracking error; ``planner/rewind.py``), which
            the trajectory stage then keeps instead (``sim/guard.move_min_separation``); None
            (every other plan): ``Ranges.min_separation`` [map units].
    """

    targets: Points2D
    paths: list[Points2D]
    tree_edges: Edges
    mode: str
    termination: str | None
    link_range: float
    start_robot: int | None = None
    candidates: Points2D = field(default_factory=lambda: np.empty((0, 2)))
    candidate_visibility: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    candidate_metric: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    candidate_robot: npt.NDArray[np.int64] = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    candidate_admissible: npt.NDArray[np.bool_] = field(default_factory=lambda: np.empty(0, dtype=bool))
    frontier_goal: Point2D | None = None
    leader_path: Points2D | None = None
    external_edges: Edges = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))
    min_separation: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode={self.mode!r}: one of {', '.join(MODES)}")


class Planner(Protocol):
    """Anything that turns a belief and the robots' positions into a ``PackPlan``.

    Planners may keep state between calls (a blacklist, a stall counter, a mode).

    External nodes (``external_nodes``) are vertices of the network that the pack must
    stay connected to but that no planner moves: a planner that keeps links (every one
    but ``frontier``) keeps each node in its tree, linked within ``link_range`` at the
    targets, and reports those links in ``PackPlan.external_edges``.
    """

    name: str

    def plan(
        self, belief: BeliefMap, positions: Points2D, external_nodes: Sequence[ExternalNode] = ()
    ) -> PackPlan:
        """Plan one iteration from ``(N, 2)`` current positions, keeping linked to ``external_nodes``."""
        ...


def fixed_node_positions(external_nodes: Sequence[ExternalNode], planner: str) -> Points2D:
    """``(K, 2)`` where each external node stands, for a planner that keeps fixed nodes only.

    Raises:
        ValueError: a node moves; keeping a link to a moving node along each move needs
            its schedule in the plan's timing, which is issue #16.
    """
    for node in external_nodes:
        if not node.fixed:
            raise ValueError(f"external node {node.name!r} moves: planner {planner!r} keeps fixed nodes only")
    return node_positions(external_nodes)


def planned_node_positions(external_nodes: Sequence[ExternalNode]) -> Points2D:
    """``(K, 2)`` where each external node will be at the end of its horizon (``planned_position``),
    for a planner that follows schedules: a fixed node's is where it stands."""
    return np.array([node.planned_position for node in external_nodes], dtype=np.float64).reshape(-1, 2)


PlannerFactory = Callable[[PlannerConfig, PackSpec, np.random.Generator], Planner]
_REGISTRY: dict[str, PlannerFactory] = {}


def robots_only(plan: PackPlan, vertices: Points2D, count: int) -> PackPlan:
    """``plan`` over robots and external nodes as a plan of the ``count`` robots, its links
    to the nodes moved to ``external_edges``; asserts that no node moved."""
    if np.any(plan.targets[count:] != vertices[count:]):
        raise AssertionError(f"an external node moved to {plan.targets[count:].tolist()}")
    inside = np.all(plan.tree_edges < count, axis=1)
    robots = plan.candidate_robot < count
    return replace(
        plan,
        targets=plan.targets[:count].copy(),
        paths=list(plan.paths[:count]),
        tree_edges=plan.tree_edges[inside].copy(),
        start_robot=plan.start_robot if plan.start_robot is not None and plan.start_robot < count else None,
        candidates=plan.candidates[robots],
        candidate_visibility=plan.candidate_visibility[robots],
        candidate_metric=plan.candidate_metric[robots],
        candidate_robot=plan.candidate_robot[robots],
        candidate_admissible=plan.candidate_admissible[robots],
        external_edges=plan.tree_edges[~inside].copy(),
    )


def register_planner(name: str, factory: PlannerFactory) -> None:
    """Make ``make_planner(name, ...)`` build planners with ``factory(config, spec, rng)``."""
    if name in _REGISTRY:
        raise ValueError(f"planner={name!r}: already registered")
    _REGISTRY[name] = factory


def known_planners() -> list[str]:
    """Names ``make_planner`` accepts."""
    return sorted(_REGISTRY)


def make_planner(name: str, config: PlannerConfig, spec: PackSpec, rng: np.random.Generator) -> Planner:
    """Build the planner registered as ``name``; ValueError lists the known names."""
    if name not in _REGISTRY:
        raise ValueError(f"planner={name!r}: one of {', '.join(known_planners())}")
    return _REGISTRY[name](config, spec, rng)


def _make_pack(config: PlannerConfig, spec: PackSpec, rng: np.random.Generator) -> Planner:
    from planner.pack import PackPlanner  # planner.pack imports this module

    return PackPlanner(config, spec)


def _make_paper_pack(config: PlannerConfig, spec: PackSpec, rng: np.random.Generator) -> Planner:
    from planner.pack import PackPlanner

    # The paper's Algorithm 3 (the leader hops, the DFS chains the rest) and its mode switch,
    # its Algorithms 1-2 scoring (each robot's own V, priced by its own path), no fallback
    paper = replace(config, follow="dfs", resume_gain=config.gain_threshold, start_robot="max-gain",
                    union_gain=False, travel_price="path", hop_gain="robot", keep_formation=False,
                    rate_switch=False, rewind_after=0, tether_guard=False, exact_spacing=False,
                    skip_creeps=False, spare_journeys=False, dash=False, scrap_gain=0.0, hop_scale=1.0,
                    hop_rings=False, scrap_goals=False, verify_unreachable=False,
                    swath_gain="off", squeeze=False, sweep=False)  # fmt: skip
    planner = PackPlanner(paper, spec)
    planner.name = "pack-paper"
    return planner



register_planner("pack", _make_pack)
register_planner("pack-paper", _make_paper_pack)
