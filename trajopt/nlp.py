"""The joint multi-segment timing NLP: all robots, all tree links, one solve.

M common knot intervals with free durations h_k; robot i's arc-length progress
s_ik at knot k lies on the path segment assigned to it for that interval
(``paths.knot_grid``), so its straight motion between knots stays on its polyline.

    min  T = sum_k h_k
    s.t. 0 <= s_i,k+1 - s_ik <= max_speed * h_k           forward, within speed
         |p_i(t_k) - p_j(t_k)|^2 <= transit_range^2       every tree edge, inner knots
         n_qk . d_q(t_k) >= r,  n_qk . d_q(t_k+1) >= r,  |n_qk| <= 1
                                                          separation of close pairs
Between knots both robots of an edge move linearly, so their distance is convex
and the knot constraints hold exactly on all of [0, T]. The link bound is the comm
models' one smooth constraint (``core.comm``): for the disc it is the link itself,
for any other model the checker asks the model. The separation uses a
separating direction n per pair and interval: the relative motion d_q stays in the
half plane ``n . d >= r``, which excludes the disc of radius r, so it is exact too.
Only pairs whose paths come within r (``paths.close_pairs``) get a slot; the slot
count is rounded up to a power of two to keep the number of NLP shapes small.

**Nodes with a given motion** (``NodeMotion``: a base station). Node q is at
``o_q + u_q t`` during the move, t_k = h_0 + ... + h_(k-1) at knot k, which is linear in
the durations; so each robot-node tree link adds

         |p_i(t_k) - o_q - u_q t_k|^2 <= transit_range^2      every knot k >= 1
         sum_k h_k <= horizon                                  the node's motion stays linear

still convex quadratic, and exact between knots (both ends move linearly). The final
knot counts here: where the node is when the robot arrives depends on T.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import numpy.typing as npt

from core.types import Edges, Points2D
from trajopt.ipopt import Problem, solve
from trajopt.paths import KnotGrid, close_pairs, knot_grid, segment_count
from trajopt.straight import incidence
from trajopt.types import NodeMotion, SolveFailure, SolverState, Trajectory

NLP_SLACK = 1e-7
"""The NLPs aim this far inside transit_range and min_separation [map units], so that
ipopt's constraint tolerance never shows as a violation in the check."""


def slot_count(pairs: int) -> int:
    """Separation slots for ``pairs`` close pairs: 0 or the next power of two."""
    return 0 if pairs == 0 else 1 << (pairs - 1).bit_length()


def interval_count(paths: list[Points2D], intervals_per_segment: int) -> int:
    """M = intervals_per_segment * (segments of the longest path), at least 1."""
    return intervals_per_segment * max(1, max(segment_count(path) for path in paths))


def separation_rows(
    robots: int, pairs: list[tuple[int, int]], slots: int, min_separation: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(K, N)`` selection matrix (+1, -1 per close pair) and ``(K,)`` radii.

    An unused slot selects nothing and gets radius -1, so its rows hold trivially.
    """
    selection, radius = np.zeros((slots, robots)), np.full(slots, -1.0)
    for slot, (first, second) in enumerate(pairs):
        selection[slot, first], selection[slot, second] = 1.0, -1.0
        radius[slot] = min_separation
    return selection, radius


def separating_guess(difference_x: np.ndarray, difference_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions ``(K, M)`` along the mean relative position of each interval."""
    mid_x = 0.5 * (difference_x[:, :-1] + difference_x[:, 1:])
    mid_y = 0.5 * (difference_y[:, :-1] + difference_y[:, 1:])
    norm = np.hypot(mid_x, mid_y)
    safe = np.where(norm > 0.0, norm, 1.0)
    return np.where(norm > 0.0, mid_x / safe, 1.0), np.where(norm > 0.0, mid_y / safe, 0.0)


def speed_bound_durations(progress: np.ndarray, max_speed: float) -> np.ndarray:
    """``(M,)`` shortest interval durations that keep ``(N, M + 1)`` progress within max_speed."""
    return np.max(np.diff(progress, axis=1), axis=0, initial=0.0) / max_speed


def _joint_problem(shape: tuple[int, ...]) -> Problem:
    """The joint NLP for N robots, M intervals, E tree edges and K separation slots."""
    return _build(*shape)


def _joint_node_problem(shape: tuple[int, ...]) -> Problem:
    """The joint NLP with F robot-node links of given motion (``_joint_problem`` plus their rows)."""
    return _build(*shape)


def _build(robots: int, intervals: int, edges: int, slots: int, node_edges: int = 0, paced: int = 0) -> Problem:
    knots = intervals + 1
    # ---- parameters ----
    offset_x, offset_y = ca.SX.sym("offset_x", robots, knots), ca.SX.sym("offset_y", robots, knots)
    direction_x, direction_y = ca.SX.sym("direction_x", robots, knots), ca.SX.sym("direction_y", robots, knots)
    edge_matrix = ca.SX.sym("incidence", edges, robots)
    selection = ca.SX.sym("selection", slots, robots)
    radius = ca.SX.sym("radius", slots)
    transit_range, max_speed = ca.SX.sym("transit_range"), ca.SX.sym("max_speed")
    # ---- decision variables ----
    progress = ca.SX.sym("s", robots, knots)  # arc length along each path [map units]
    duration = ca.SX.sym("h", intervals)  # length of each knot interval [s]
    normal_x, normal_y = ca.SX.sym("n_x", slots, intervals), ca.SX.sym("n_y", slots, intervals)

    position_x = offset_x + progress * direction_x
    position_y = offset_y + progress * direction_y
    step = progress[:, 1:] - progress[:, :-1]
    constraints = []
    # ---- constraints (all of the form g >= 0) ----
    # every robot moves forward along its path within its speed limit
    constraints += [ca.vec(step), ca.vec(max_speed * ca.repmat(duration.T, robots, 1) - step)]
    # every tree link stays within range (knots 0 and M are data, checked before)
    edge_x = ca.mtimes(edge_matrix, position_x)[:, 1:-1]
    edge_y = ca.mtimes(edge_matrix, position_y)[:, 1:-1]
    constraints += [ca.vec(transit_range**2 - edge_x**2 - edge_y**2)]
    # close pairs stay apart: both ends of each interval beyond a separating line
    gap_x, gap_y = ca.mtimes(selection, position_x), ca.mtimes(selection, position_y)
    radii = ca.repmat(radius, 1, intervals)
    constraints += [
        ca.vec(normal_x * gap_x[:, :-1] + normal_y * gap_y[:, :-1] - radii),
        ca.vec(normal_x * gap_x[:, 1:] + normal_y * gap_y[:, 1:] - radii),
        ca.vec(1.0 - normal_x**2 - normal_y**2),
    ]
    node_parameters = []
    if node_edges:
        node_robot = ca.SX.sym("node_robot", node_edges, robots)  # one 1 per row: the link's robot
        origin_x, origin_y = ca.SX.sym("origin_x", node_edges), ca.SX.sym("origin_y", node_edges)
        velocity_x, velocity_y = ca.SX.sym("velocity_x", node_edges), ca.SX.sym("velocity_y", node_edges)
        horizon, node_range = ca.SX.sym("horizon"), ca.SX.sym("node_range")
        node_parameters = [ca.vec(node_robot), origin_x, origin_y, velocity_x, velocity_y, horizon, node_range]
        knot_time = ca.cumsum(duration).T  # (1, M): t_1 ... t_M
        # every tree link to a node stays within range at every knot, the last one too
        link_x = ca.mtimes(node_robot, position_x)[:, 1:] - ca.repmat(origin_x, 1, intervals) - velocity_x @ knot_time
        link_y = ca.mtimes(node_robot, position_y)[:, 1:] - ca.repmat(origin_y, 1, intervals) - velocity_y @ knot_time
        constraints += [ca.vec(node_range**2 - link_x**2 - link_y**2)]
        # the move ends before the node's next corner
        constraints += [horizon - ca.sum1(duration)]
        if paced:  # ... and lasts long enough to keep pace with a moving node
            least = ca.SX.sym("min_duration")
            node_parameters.append(least)
            constraints += [ca.sum1(duration) - least]
    g = ca.vertcat(*constraints)
    return Problem(
        x=ca.vertcat(ca.vec(progress), duration, ca.vec(normal_x), ca.vec(normal_y)),
        p=ca.vertcat(
            ca.vec(offset_x), ca.vec(offset_y), ca.vec(direction_x), ca.vec(direction_y),
            ca.vec(edge_matrix), ca.vec(selection), radius, transit_range, max_speed, *node_parameters,
        ),
        f=ca.sum1(duration),
        g=g,
        lower_g=np.zeros(g.shape[0]),
        upper_g=np.full(g.shape[0], np.inf),
    )


HORIZON_CAP = 1e6
"""The horizon the NLP sees for nodes that never turn (a fixed base: ``inf``) [s]."""


def knots_of(robots: int, intervals: int) -> slice:
    """Where the durations sit in the joint NLP's decision vector."""
    start = robots * (intervals + 1)
    return slice(start, start + intervals)


def fit_horizon(durations: np.ndarray, horizon: float, least: float = 0.0) -> np.ndarray:
    """Durations scaled to sum to between ``least`` and ``horizon`` (a start point, not a solution)."""
    total = float(durations.sum())
    if np.isfinite(horizon) and total > horizon > 0:
        return durations * (horizon / total)
    goal = min(least, horizon)
    if goal > 0 and total < goal:
        return durations * (goal / total) if total > 0 else np.full(len(durations), goal / len(durations))
    return durations


def grid_trajectory(grid: KnotGrid, progress: np.ndarray, durations: np.ndarray, paths: list[Points2D]) -> Trajectory:
    """Knot positions of a solved grid, with the exact starts and targets at the ends."""
    positions = grid.points(progress)
    positions[0] = [np.asarray(path, dtype=float).reshape(-1, 2)[0] for path in paths]
    positions[-1] = [np.asarray(path, dtype=float).reshape(-1, 2)[-1] for path in paths]
    return Trajectory(np.concatenate([[0.0], np.cumsum(np.maximum(durations, 0.0))]), positions)


SEPARATION_ROUNDS = 4
"""Solves of the joint NLP at most, each adding the pairs that came too close."""


def pair_closest_approach(trajectory: Trajectory) -> npt.NDArray[np.float64]:
    """``(N, N)`` exact smallest distance of every two robots over a piecewise-linear trajectory."""
    first, second = np.triu_indices(trajectory.robots, k=1)
    gap = trajectory.positions[:, first] - trajectory.positions[:, second]  # (S, P, 2)
    result = np.full((trajectory.robots, trajectory.robots), np.inf)
    if len(gap) == 1:
        result[first, second] = np.linalg.norm(gap[0], axis=-1)
        return result
    here, along = gap[:-1], np.diff(gap, axis=0)
    squared = np.sum(along * along, axis=-1)
    fraction = np.clip(-np.sum(here * along, axis=-1) / np.where(squared > 0, squared, 1.0), 0.0, 1.0)
    closest = np.linalg.norm(here + fraction[..., None] * along, axis=-1).min(axis=0)
    result[first, second] = closest
    return result


def solve_joint_state(
    paths: list[Points2D],
    tree_edges: Edges,
    *,
    transit_range: float,
    max_speed: float,
    min_separation: float,
    intervals: int,
    assignment: str = "index",
    max_iterations: int = 200,
    warm_start: SolverState | None = None,
    nodes: NodeMotion | None = None,
) -> tuple[Trajectory, SolverState] | SolveFailure:
    """Solve the joint NLP; the trajectory with its solver state, or why it failed.

    ``nodes``: links to nodes whose motion is given, constrained at every knot (module docstring).

    Without separation slots the NLP is convex (linear objective and speeds,
    convex quadratic links), so ipopt's answer is global for the knot grid. Pairs
    that then come too close get slots and the NLP is solved again, up to
    SEPARATION_ROUNDS times, starting from the previous solution.
    """
    grid = knot_grid(paths, intervals, assignment)
    candidates = set(close_pairs(paths, min_separation))
    same_grid = warm_start is not None and warm_start.assignment == assignment
    active = sorted(candidates & set(warm_start.pairs)) if same_grid and warm_start is not None else []
    progress, durations = grid.guess, speed_bound_durations(grid.guess, max_speed)
    for round_index in range(SEPARATION_ROUNDS):
        result = _solve_once(
            grid, paths, tree_edges, active, progress, durations, transit_range=transit_range, max_speed=max_speed,
            min_separation=min_separation, max_iterations=max_iterations, assignment=assignment,
            warm_start=warm_start if same_grid and round_index == 0 else None, nodes=nodes,
        )
        if isinstance(result, SolveFailure):
            return result
        trajectory, state, progress, durations = result
        closest = pair_closest_approach(trajectory)
        new = sorted(pair for pair in candidates - set(active) if closest[pair] < min_separation)
        if not new:
            return trajectory, state
        active = sorted(set(active) | set(new))
    return SolveFailure(reason=f"separation unresolved after {SEPARATION_ROUNDS} rounds", stage="joint")


def _solve_once(
    grid: KnotGrid,
    paths: list[Points2D],
    tree_edges: Edges,
    pairs: list[tuple[int, int]],
    progress: npt.NDArray[np.float64],
    durations: npt.NDArray[np.float64],
    *,
    transit_range: float,
    max_speed: float,
    min_separation: float,
    max_iterations: int,
    assignment: str,
    warm_start: SolverState | None,
    nodes: NodeMotion | None = None,
) -> tuple[Trajectory, SolverState, npt.NDArray[np.float64], npt.NDArray[np.float64]] | SolveFailure:
    """One joint solve with separation slots for ``pairs``, started at (progress, durations)."""
    robots, intervals = len(paths), grid.intervals
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    slots = slot_count(len(pairs))
    selection, radius = separation_rows(robots, pairs, slots, min_separation)

    # ---- start point: given progress, as fast as the slowest robot allows ----
    guess_points = grid.points(progress)  # (M + 1, N, 2)
    normal_x, normal_y = separating_guess(selection @ guess_points[..., 0].T, selection @ guess_points[..., 1].T)
    x0 = np.concatenate([
        progress.ravel(order="F"), np.maximum(durations, speed_bound_durations(progress, max_speed)),
        normal_x.ravel(order="F"), normal_y.ravel(order="F"),
    ])
    free = np.full(2 * slots * intervals, np.inf)
    lower_x = np.concatenate([grid.lower.ravel(order="F"), np.zeros(intervals), -free])
    upper_x = np.concatenate([grid.upper.ravel(order="F"), np.full(intervals, np.inf), free])
    parameters = np.concatenate([
        grid.offset[..., 0].ravel(order="F"), grid.offset[..., 1].ravel(order="F"),
        grid.direction[..., 0].ravel(order="F"), grid.direction[..., 1].ravel(order="F"),
        incidence(edges, robots).ravel(order="F"), selection.ravel(order="F"), radius,
        [transit_range - NLP_SLACK, max_speed],
    ])
    builder = _joint_problem
    shape: tuple[int, ...] = (robots, intervals, len(edges), slots)
    if nodes is not None and len(nodes.edges):
        links = nodes.edges
        node_robot = np.zeros((len(links), robots))
        node_robot[np.arange(len(links)), links[:, 0]] = 1.0
        origins, velocities = nodes.origins[links[:, 1]], nodes.velocities[links[:, 1]]
        parameters = np.concatenate([
            parameters, node_robot.ravel(order="F"), origins[:, 0], origins[:, 1], velocities[:, 0], velocities[:, 1],
            [min(nodes.horizon, HORIZON_CAP), nodes.limit(transit_range) - NLP_SLACK],
            [min(nodes.min_duration, nodes.horizon)] if nodes.min_duration > 0 else [],
        ])
        builder, shape = _joint_node_problem, (*shape, len(links), int(nodes.min_duration > 0))
        # start no later than the horizon allows
        x0[knots_of(robots, intervals)] = fit_horizon(x0[knots_of(robots, intervals)], nodes.horizon,
                                                       nodes.min_duration)  # fmt: skip
    solution = solve(
        builder, shape, x0=x0, parameters=parameters,
        lower_x=lower_x, upper_x=upper_x, max_iterations=max_iterations, warm_start=warm_start,
    )
    if isinstance(solution, str):
        return SolveFailure(reason=solution, stage="joint")
    knots = robots * (intervals + 1)
    progress = solution.x[:knots].reshape((robots, intervals + 1), order="F")
    durations = solution.x[knots : knots + intervals]
    state = SolverState(solution.state.shape, solution.state.x, solution.state.lam_x, solution.state.lam_g,
                        pairs=tuple(pairs), assignment=assignment)
    return grid_trajectory(grid, progress, durations, paths), state, progress, durations


def solve_joint(
    paths: list[Points2D],
    tree_edges: Edges,
    *,
    transit_range: float,
    max_speed: float,
    min_separation: float,
    intervals: int,
    assignment: str = "index",
    max_iterations: int = 200,
) -> Trajectory | SolveFailure:
    """Solve the joint NLP for the whole tree; the trajectory, or why it failed.

    Args:
        paths: N polylines ``(K_i, 2)``, each from its robot's start to its target.
        tree_edges: ``(E, 2)`` parent -> child robot indices of the spanning tree.
        transit_range: largest allowed tree-edge distance [map units].
        max_speed: speed limit of every robot [map units/s].
        min_separation: smallest allowed distance of two robots [map units].
        intervals: M, the number of common knot intervals (>= segments of any path).
        assignment: corner-to-knot rule of the grid, "index" or "arc" (paths.ASSIGNMENTS).
        max_iterations: ipopt iteration limit.
    """
    result = solve_joint_state(
        paths, tree_edges, transit_range=transit_range, max_speed=max_speed, min_separation=min_separation,
        intervals=intervals, assignment=assignment, max_iterations=max_iterations,
    )
    return result if isinstance(result, SolveFailure) else result[0]
