"""``plan_motion``: the one entry point the run loop calls."""

from __future__ import annotations

import time
from functools import partial
from typing import TypedDict

import numpy as np

from core.comm import CommModel
from core.log import get_logger
from core.types import Edges, Points2D
from trajopt.check import check_trajectory
from trajopt.decompose import solve_decomposed
from trajopt.fallback import connected_prefix, halt
from trajopt.nlp import interval_count, solve_joint_state
from trajopt.paths import ASSIGNMENTS, segment_count
from trajopt.straight import solve_straight
from trajopt.types import MotionPlan, NodeMotion, SolveFailure, SolverState, Trajectory, TrajOptConfig

log = get_logger(__name__)


def plan_motion(
    starts: Points2D,
    paths: list[Points2D],
    tree_edges: Edges,
    *,
    transit_range: float,
    max_speed: float,
    min_separation: float,
    config: TrajOptConfig = TrajOptConfig(),
    warm_start: MotionPlan | None = None,
    model: CommModel | None = None,
    nodes: NodeMotion | None = None,
) -> MotionPlan:
    """Time the pack's motion along its paths so every tree link stays in range.

    Order of attempts; the first whose trajectory passes ``check_trajectory`` wins:

    1. ``"straight"``: when every path is one segment (and ``config.use_straight``),
       the paper's synchronous straight-line NLP, eqs. (1)-(4). Its T is
       max |target - start| / max_speed; it can fail the check only on separation.
    2. ``config.method``: the joint or the decomposed multi-segment NLP.
    3. ``"fallback:synchronous"`` / ``"fallback:prefix"``, when an NLP fails (ipopt
       status, or its result fails the check) or the targets are not connected or
       too close: the synchronous schedule, cut exactly before its first link
       break or near miss. Connected by construction; the pack stops part way and
       the caller replans from there ("fallback:synchronous" when nothing is cut).
    4. ``"fallback:halt"``: everyone stays put, when the starts themselves are not
       connected or too close, or the prefix has zero length.

    Args:
        starts: ``(N, 2)`` robot positions [map units].
        paths: N polylines ``(K_i, 2)`` with ``paths[i][0] == starts[i]`` and
            ``paths[i][-1]`` the target; ``K_i == 1`` for a robot that stays put.
        tree_edges: ``(E, 2)`` parent -> child robot indices of the spanning tree.
        transit_range: the largest tree-edge distance at any time: R_c * (1 -
            transit_margin), the comm models' shared smooth constraint (``core.comm``),
            or longer when a link already starts longer [map units].
        max_speed: speed limit of every robot [map units/s].
        min_separation: 2 * radius + clearance [map units].
        config: solver settings.
        warm_start: a previous plan whose NLP solution seeds this solve.
        model: the comm model; when given, every check also asks it whether each tree link
            that holds at the start holds throughout (``check_trajectory``), and the prefix
            fallback is cut before the model drops one. The NLPs keep the distance bound only.
        nodes: nodes whose motion is given (a base station) and the tree links to them:
            the joint NLP and each solve of the decomposed one constrain those links at
            every knot, the check and the prefix fallback test them, and no motion outlasts
            their horizon. The straight solve is tried only when no node moves (its T
            ignores them).

    Returns:
        The plan; ``failure`` is set whenever a fallback was used.

    Raises:
        ValueError: malformed input (shapes, indices, paths not starting at starts).
    """
    begin = time.perf_counter()
    starts, paths, edges = _validated(starts, paths, tree_edges, transit_range, max_speed, min_separation)
    targets = np.stack([path[-1] for path in paths])
    check = partial(
        check_trajectory, tree_edges=edges, transit_range=transit_range, min_separation=min_separation,
        step=config.check_step, max_speed=max_speed, tolerance=config.tolerance, model=model, nodes=nodes,
    )

    def finish(trajectory: Trajectory, method: str, failure: SolveFailure | None = None,
               state: SolverState | None = None) -> MotionPlan:
        return MotionPlan(trajectory, method, (time.perf_counter() - begin) * 1e3, failure, state)

    start_failure = _configuration_failure(starts, edges, transit_range, min_separation, config.tolerance, "starts")
    if start_failure is None and nodes is not None and len(nodes.edges):
        start_failure = _node_failure(starts, nodes, nodes.limit(transit_range), config.tolerance)
    if start_failure is not None:
        return finish(halt(starts), "fallback:halt", start_failure)
    failure = _configuration_failure(targets, edges, transit_range, min_separation, config.tolerance, "targets")

    if failure is None:
        straight = config.use_straight and all(segment_count(path) <= 1 for path in paths)
        straight = straight and (nodes is None or not nodes.moving)
        if straight:
            result = solve_straight(starts, targets, edges, transit_range=transit_range, max_speed=max_speed,
                                    max_iterations=config.max_iterations)
            if isinstance(result, Trajectory) and check(result).ok:
                return finish(result, "straight")
            log.debug("straight-line solve not usable (%s); solving the %s NLP", _why(result), config.method)
        state = warm_start.solver_state if (warm_start is not None and config.warm_start) else None
        solved = _solve(paths, edges, transit_range, max_speed, min_separation, config, state, nodes)
        if isinstance(solved, SolveFailure):
            failure = solved
        else:
            trajectory, state = solved
            verdict = check(trajectory)
            if verdict.ok:
                return finish(trajectory, config.method, state=state)
            failure = SolveFailure(
                reason=f"check failed: max edge {verdict.max_edge:.6g}, min separation {verdict.closest_distance:.6g}",
                stage=config.method,
            )

    prefix = connected_prefix(
        paths, edges, transit_range=transit_range, max_speed=max_speed, min_separation=min_separation, model=model,
        nodes=nodes,
    )
    if prefix.duration > 0.0 and check(prefix).ok:
        reached = np.allclose(prefix.positions[-1], targets)
        return finish(prefix, "fallback:synchronous" if reached else "fallback:prefix", failure)
    return finish(halt(starts), "fallback:halt", failure)


def _why(result: Trajectory | SolveFailure) -> str:
    return f"{result.stage}: {result.reason}" if isinstance(result, SolveFailure) else "it failed the check"


class _GridArguments(TypedDict):
    """The keywords that both multi-segment solvers take."""

    transit_range: float
    max_speed: float
    min_separation: float
    intervals: int
    assignment: str
    max_iterations: int


def _solve(
    paths: list[Points2D], edges: Edges, transit_range: float, max_speed: float, min_separation: float,
    config: TrajOptConfig, state: SolverState | None, nodes: NodeMotion | None = None,
) -> tuple[Trajectory, SolverState | None] | SolveFailure:
    """The configured multi-segment NLP, on each corner assignment of the knot grid in turn."""
    intervals = interval_count(paths, config.intervals_per_segment)
    single_segment = all(segment_count(path) <= 1 for path in paths)
    assignments: tuple[str, ...] = ASSIGNMENTS[:1] if single_segment else ASSIGNMENTS  # one segment: no corners
    if state is not None and state.assignment in assignments:  # the assignment that worked last time first
        assignments = (state.assignment, *(a for a in assignments if a != state.assignment))
    reasons = []
    for assignment in assignments:
        arguments: _GridArguments = {
            "transit_range": transit_range, "max_speed": max_speed, "min_separation": min_separation,
            "intervals": intervals, "assignment": assignment, "max_iterations": config.max_iterations,
        }
        solved: tuple[Trajectory, SolverState | None] | SolveFailure
        if config.method == "decomposed":
            result = solve_decomposed(paths, edges, nodes=nodes, **arguments)
            solved = result if isinstance(result, SolveFailure) else (result, None)
        else:
            solved = solve_joint_state(paths, edges, warm_start=state, nodes=nodes, **arguments)
        if not isinstance(solved, SolveFailure):
            return solved
        reasons.append(f"{assignment}: {solved.reason} ({solved.stage})")
        log.debug("%s NLP failed with corner assignment %s: %s", config.method, assignment, solved.reason)
    return SolveFailure(reason="; ".join(reasons), stage=config.method)


def _node_failure(starts: Points2D, nodes: NodeMotion, transit_range: float, tolerance: float) -> SolveFailure | None:
    """Why the starts already break a link to a node, or None."""
    distance = np.linalg.norm(starts[nodes.edges[:, 0]] - nodes.origins[nodes.edges[:, 1]], axis=1)
    if distance.max() > transit_range + tolerance:
        worst = int(np.argmax(distance))
        robot, node = nodes.edges[worst].tolist()
        return SolveFailure(reason=f"starts not connected: robot {robot} is {distance[worst]:.6g} from node {node} "
                            f"> transit_range {transit_range:.6g}", stage="input")  # fmt: skip
    return None


def _configuration_failure(
    positions: Points2D, edges: Edges, transit_range: float, min_separation: float, tolerance: float, name: str
) -> SolveFailure | None:
    """Why ``positions`` violate a tree link or the separation, or None."""
    if len(edges):
        distance = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
        if distance.max() > transit_range + tolerance:
            worst = int(np.argmax(distance))
            return SolveFailure(
                reason=f"{name} not connected: edge {tuple(edges[worst].tolist())} is {distance[worst]:.6g} "
                f"> transit_range {transit_range:.6g}",
                stage="input",
            )
    first, second = np.triu_indices(len(positions), k=1)
    if len(first):
        gap = np.linalg.norm(positions[first] - positions[second], axis=1)
        if gap.min() < min_separation - tolerance:
            worst = int(np.argmin(gap))
            return SolveFailure(
                reason=f"{name} too close: robots ({first[worst]}, {second[worst]}) are {gap[worst]:.6g} "
                f"< min_separation {min_separation:.6g}",
                stage="input",
            )
    return None


def _validated(
    starts: Points2D, paths: list[Points2D], tree_edges: Edges, transit_range: float, max_speed: float,
    min_separation: float,
) -> tuple[Points2D, list[Points2D], Edges]:
    """Arrays of the right shapes, or ValueError naming the argument and the value."""
    starts = np.asarray(starts, dtype=float)
    if starts.ndim != 2 or starts.shape[1] != 2 or len(starts) == 0:
        raise ValueError(f"plan_motion: starts has shape {starts.shape}; expected (N, 2) with N >= 1")
    if len(paths) != len(starts):
        raise ValueError(f"plan_motion: {len(paths)} paths for {len(starts)} starts; expected one path per robot")
    clean = []
    for robot, raw in enumerate(paths):
        path = np.asarray(raw, dtype=float)
        if path.ndim != 2 or path.shape[1] != 2 or len(path) == 0 or not np.all(np.isfinite(path)):
            raise ValueError(f"plan_motion: paths[{robot}] has shape {path.shape}; expected finite (K, 2), K >= 1")
        if not np.allclose(path[0], starts[robot], atol=1e-6):
            raise ValueError(f"plan_motion: paths[{robot}][0] = {path[0].tolist()} is not starts[{robot}] = "
                             f"{starts[robot].tolist()}")
        clean.append(path)
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    if len(edges) and (edges.min() < 0 or edges.max() >= len(starts)):
        raise ValueError(f"plan_motion: tree_edges hold indices outside [0, {len(starts) - 1}]")
    for name, value in (("transit_range", transit_range), ("max_speed", max_speed)):
        if not value > 0.0:
            raise ValueError(f"plan_motion: {name} = {value}; expected > 0")
    if not min_separation >= 0.0:
        raise ValueError(f"plan_motion: min_separation = {min_separation}; expected >= 0")
    return starts, clean, edges
