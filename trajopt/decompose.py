"""The paper's tree decomposition of the timing problem (section II-D).

"The initial pair is so chosen that it contains the robot with maximum number of
links": solve that robot and its best-linked neighbour jointly, then add the other
robots one at a time in breadth-first order, each linked to its already solved
tree neighbour, "with these trajectories as the inputs".

Every robot uses the same knot grid as the joint NLP. A solved robot keeps its
knot positions; later solves may only stretch the knot durations h_k, which keeps
all earlier links (their knot distances do not change, so convexity still holds)
and bounds h_k from below by the solved robots' speed limits.

**Nodes with a given motion** (``NodeMotion``: a base station). A robot-node link is a
per-robot constraint, since the node's trajectory is given: node q is at ``o_q + u_q t_k``
at knot k, t_k = h_0 + ... + h_(k-1). The first pair's joint solve holds its own node
links; each later solve holds its robot's node links (its knot positions free) and, since
it may change the durations and so where a moving node is at each knot, every node link
of the robots solved before (their knot positions fixed: a convex constraint on the h_k
alone), besides ``sum h_k <= horizon`` (and ``>= min_duration``). A robot without a
robot-robot link is solved the same way, without a parent. So every solved link, to a
robot or to a node, holds at the knots of the final grid, and each is exact between
knots as in the joint NLP (``trajopt/nlp.py``).
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace

import casadi as ca
import numpy as np

from core.types import Edges, Points2D
from trajopt.ipopt import Problem, solve
from trajopt.nlp import (
    HORIZON_CAP,
    NLP_SLACK,
    fit_horizon,
    grid_trajectory,
    separating_guess,
    slot_count,
    solve_joint_state,
    speed_bound_durations,
)
from trajopt.paths import KnotGrid, knot_grid, path_distances
from trajopt.types import NodeMotion, SolveFailure, Trajectory


def solve_order(robots: int, tree_edges: Edges) -> list[tuple[int, int]]:
    """``(robot, solved neighbour)`` in the paper's order; the first pair is (hub, partner).

    The hub has the most links (lowest index on ties); its partner is its
    neighbour with the most links. Robots in another tree component (a forest)
    start a new hub with neighbour -1.
    """
    neighbours: list[list[int]] = [[] for _ in range(robots)]
    for parent, child in np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2):
        neighbours[int(parent)].append(int(child))
        neighbours[int(child)].append(int(parent))
    degree = np.array([len(n) for n in neighbours])
    order: list[tuple[int, int]] = []
    solved = np.zeros(robots, dtype=bool)
    while not solved.all():
        hub = int(np.argmax(np.where(solved, -1, degree)))
        solved[hub] = True
        order.append((hub, -1))
        queue = deque([hub])
        if neighbours[hub]:
            partner = max(neighbours[hub], key=lambda robot: (degree[robot], -robot))
            solved[partner] = True
            order.append((partner, hub))
            queue.append(partner)
        while queue:
            robot = queue.popleft()
            for neighbour in sorted(neighbours[robot]):
                if not solved[neighbour]:
                    solved[neighbour] = True
                    order.append((neighbour, robot))
                    queue.append(neighbour)
    return order


def _child_problem(shape: tuple[int, ...]) -> Problem:
    """One robot's timing given its solved parent and K solved robots to keep away from."""
    return _child_build(*shape)


def _child_node_problem(shape: tuple[int, ...]) -> Problem:
    """``_child_problem`` plus F node-link rows (module docstring); its parent link may be off."""
    return _child_build(*shape)


def _child_build(intervals: int, slots: int, links: int = 0, paced: int = 0) -> Problem:
    knots = intervals + 1
    # ---- parameters ----
    offset_x, offset_y = ca.SX.sym("offset_x", knots), ca.SX.sym("offset_y", knots)
    direction_x, direction_y = ca.SX.sym("direction_x", knots), ca.SX.sym("direction_y", knots)
    parent_x, parent_y = ca.SX.sym("parent_x", knots), ca.SX.sym("parent_y", knots)
    other_x, other_y = ca.SX.sym("other_x", slots, knots), ca.SX.sym("other_y", slots, knots)
    radius = ca.SX.sym("radius", slots)
    transit_range, max_speed = ca.SX.sym("transit_range"), ca.SX.sym("max_speed")
    # ---- decision variables ----
    progress = ca.SX.sym("s", knots)
    duration = ca.SX.sym("h", intervals)
    normal_x, normal_y = ca.SX.sym("n_x", slots, intervals), ca.SX.sym("n_y", slots, intervals)

    position_x = offset_x + progress * direction_x
    position_y = offset_y + progress * direction_y
    step = progress[1:] - progress[:-1]
    # ---- constraints (all of the form g >= 0) ----
    # the robot moves forward along its path within its speed limit
    constraints = [step, max_speed * duration - step]
    # its link to the solved parent stays within range at the inner knots (weight 0: no parent)
    if links:
        parent_weight = ca.SX.sym("parent_weight")
        parent_gap = (position_x - parent_x) ** 2 + (position_y - parent_y) ** 2
        constraints += [(transit_range**2 - parent_weight * parent_gap)[1:-1]]
    else:  # written as before the node rows came, so that a solve without nodes is bit for bit the same
        constraints += [(transit_range**2 - (position_x - parent_x) ** 2 - (position_y - parent_y) ** 2)[1:-1]]
    # it stays apart from nearby solved robots (separating line per interval)
    gap_x = ca.repmat(position_x.T, slots, 1) - other_x
    gap_y = ca.repmat(position_y.T, slots, 1) - other_y
    radii = ca.repmat(radius, 1, intervals)
    constraints += [
        ca.vec(normal_x * gap_x[:, :-1] + normal_y * gap_y[:, :-1] - radii),
        ca.vec(normal_x * gap_x[:, 1:] + normal_y * gap_y[:, 1:] - radii),
        ca.vec(1.0 - normal_x**2 - normal_y**2),
    ]
    node_parameters = []
    if links:
        # row j: a node link of this robot (own = 1, its knots free) or of a solved one (own = 0,
        # its knots ``fixed``); the node at o + u t_k, t_k linear in the durations
        own = ca.SX.sym("own", links)
        fixed_x, fixed_y = ca.SX.sym("fixed_x", links, knots), ca.SX.sym("fixed_y", links, knots)
        origin_x, origin_y = ca.SX.sym("origin_x", links), ca.SX.sym("origin_y", links)
        velocity_x, velocity_y = ca.SX.sym("velocity_x", links), ca.SX.sym("velocity_y", links)
        horizon, node_range = ca.SX.sym("horizon"), ca.SX.sym("node_range")
        knot_time = ca.cumsum(duration).T  # (1, M): t_1 ... t_M
        robot_x = (ca.mtimes(own, position_x.T) + fixed_x)[:, 1:]
        robot_y = (ca.mtimes(own, position_y.T) + fixed_y)[:, 1:]
        link_x = robot_x - ca.repmat(origin_x, 1, intervals) - velocity_x @ knot_time
        link_y = robot_y - ca.repmat(origin_y, 1, intervals) - velocity_y @ knot_time
        constraints += [ca.vec(node_range**2 - link_x**2 - link_y**2), horizon - ca.sum1(duration)]
        node_parameters = [parent_weight, own, ca.vec(fixed_x), ca.vec(fixed_y), origin_x, origin_y,
                           velocity_x, velocity_y, horizon, node_range]  # fmt: skip
        if paced:
            least = ca.SX.sym("min_duration")
            node_parameters.append(least)
            constraints += [ca.sum1(duration) - least]
    g = ca.vertcat(*constraints)
    return Problem(
        x=ca.vertcat(progress, duration, ca.vec(normal_x), ca.vec(normal_y)),
        p=ca.vertcat(
            offset_x, offset_y, direction_x, direction_y, parent_x, parent_y,
            ca.vec(other_x), ca.vec(other_y), radius, transit_range, max_speed, *node_parameters,
        ),
        f=ca.sum1(duration),
        g=g,
        lower_g=np.zeros(g.shape[0]),
        upper_g=np.full(g.shape[0], np.inf),
    )


def solve_decomposed(
    paths: list[Points2D],
    tree_edges: Edges,
    *,
    transit_range: float,
    max_speed: float,
    min_separation: float,
    intervals: int,
    assignment: str = "index",
    max_iterations: int = 200,
    nodes: NodeMotion | None = None,
) -> Trajectory | SolveFailure:
    """Solve the hub pair, then each further robot given the solved ones (paper II-D).

    Arguments as ``nlp.solve_joint``; ``nodes``: links to nodes whose motion is given, held
    by every solve (module docstring). Costs N - 1 small NLP solves (N with nodes and a
    robot without robot-robot links).
    """
    robots = len(paths)
    grid = knot_grid(paths, intervals, assignment)
    order = solve_order(robots, tree_edges)
    near = path_distances(paths) < min_separation * (1.0 + 1e-9)
    progress = grid.guess.copy()
    durations = np.zeros(intervals)
    solved: list[int] = []
    position = grid.points(progress)  # (M + 1, N, 2), updated as robots are solved
    linked = nodes if nodes is not None and len(nodes.edges) else None

    for index, (robot, parent) in enumerate(order):
        if parent < 0 and index + 1 < len(order) and order[index + 1][1] == robot:
            continue  # a hub is solved together with its partner, below
        if parent < 0 and linked is None:  # a robot without links: as fast as it may
            solved.append(robot)
            durations = np.maximum(durations, speed_bound_durations(grid.guess[[robot]], max_speed))
            continue
        if parent >= 0 and parent not in solved:  # the first pair: the joint NLP on two robots
            pair = [parent, robot]
            result = solve_joint_state(
                [paths[parent], paths[robot]], np.array([[0, 1]]), transit_range=transit_range,
                max_speed=max_speed, min_separation=min_separation, intervals=intervals,
                assignment=assignment, max_iterations=max_iterations,
                nodes=None if linked is None else _pair_nodes(linked, pair),
            )
            if isinstance(result, SolveFailure):
                return SolveFailure(reason=result.reason, stage=f"decomposed: pair {parent}-{robot}")
            trajectory = result[0]
            durations = np.diff(trajectory.times)
            for column, member in enumerate(pair):
                progress[member] = _progress_of(grid, member, trajectory.positions[:, column])
            solved += pair
            position = grid.points(progress)
            continue
        failure = _solve_child(
            grid, robot, parent, solved, near, progress, durations, position,
            transit_range=transit_range, max_speed=max_speed, min_separation=min_separation,
            max_iterations=max_iterations, nodes=linked,
        )
        if failure is not None:
            return failure
        solved.append(robot)
        position = grid.points(progress)

    return grid_trajectory(grid, progress, durations, paths)


def _pair_nodes(nodes: NodeMotion, pair: list[int]) -> NodeMotion:
    """``nodes`` with only the links of the two robots of ``pair``, renumbered 0 and 1."""
    rows = [(pair.index(int(robot)), int(node)) for robot, node in nodes.edges if int(robot) in pair]
    return replace(nodes, edges=np.array(rows, dtype=np.int64).reshape(-1, 2))


def _progress_of(grid: KnotGrid, robot: int, points: np.ndarray) -> np.ndarray:
    """Arc-length progress of ``(M + 1, 2)`` knot points on the robot's grid lines."""
    along = np.sum((points - grid.offset[robot]) * grid.direction[robot], axis=1)
    return np.clip(along, grid.lower[robot], grid.upper[robot])


def _node_rows(
    nodes: NodeMotion, robot: int, solved: list[int], position: np.ndarray, transit_range: float
) -> tuple[int, int, list[np.ndarray]]:
    """The node-link rows of one child solve: its shape (rows, paced) and its parameters after the
    parent weight (module docstring); unused rows select nothing and hold trivially."""
    links = [(int(r), int(q)) for r, q in nodes.edges if int(r) == robot or int(r) in solved]
    rows, knots = max(slot_count(len(links)), 1), position.shape[0]  # one row at least: the horizon's
    own, fixed = np.zeros(rows), np.zeros((rows, knots, 2))
    origin, velocity = np.zeros((rows, 2)), np.zeros((rows, 2))
    for row, (member, node) in enumerate(links):
        if member == robot:
            own[row] = 1.0
        else:
            fixed[row] = position[:, member]
        origin[row], velocity[row] = nodes.origins[node], nodes.velocities[node]
    paced = int(nodes.min_duration > 0)
    parameters = [
        own, fixed[..., 0].ravel(order="F"), fixed[..., 1].ravel(order="F"), origin[:, 0], origin[:, 1],
        velocity[:, 0], velocity[:, 1], [min(nodes.horizon, HORIZON_CAP), nodes.limit(transit_range) - NLP_SLACK],
        [min(nodes.min_duration, nodes.horizon)] if paced else [],
    ]
    return rows, paced, [np.asarray(p, dtype=np.float64) for p in parameters]


def _solve_child(
    grid: KnotGrid,
    robot: int,
    parent: int,
    solved: list[int],
    near: np.ndarray,
    progress: np.ndarray,
    durations: np.ndarray,
    position: np.ndarray,
    *,
    transit_range: float, max_speed: float, min_separation: float, max_iterations: int,
    nodes: NodeMotion | None = None,
) -> SolveFailure | None:
    """Solve one robot against its solved parent (``parent`` -1: none, with ``nodes`` only) and the
    node links of ``nodes``; updates progress and durations in place."""
    intervals = grid.intervals
    others = [other for other in solved if near[robot, other]]
    slots = slot_count(len(others))
    other_x, other_y = np.zeros((slots, intervals + 1)), np.zeros((slots, intervals + 1))
    radius = np.full(slots, -1.0)
    other_x[: len(others)] = position[:, others, 0].T
    other_y[: len(others)] = position[:, others, 1].T
    radius[: len(others)] = min_separation

    own = grid.points(grid.guess)[:, robot]
    normal_x, normal_y = separating_guess(own[:, 0] - other_x, own[:, 1] - other_y)
    # the solved robots' speed limits bound the knot durations from below
    floor = speed_bound_durations(progress[solved], max_speed)
    start_durations = np.maximum(durations, speed_bound_durations(grid.guess[[robot]], max_speed))
    parent_at = position[:, parent] if parent >= 0 else np.zeros((intervals + 1, 2))
    builder = _child_problem
    node_parameters: list[np.ndarray] = []
    shape: tuple[int, ...] = (intervals, slots)
    if nodes is not None:
        rows, paced, node_parameters = _node_rows(nodes, robot, solved, position, transit_range)
        node_parameters = [np.array([1.0 if parent >= 0 else 0.0]), *node_parameters]
        builder, shape = _child_node_problem, (intervals, slots, rows, paced)
        start_durations = fit_horizon(start_durations, nodes.horizon, nodes.min_duration)
    x0 = np.concatenate([grid.guess[robot], start_durations, normal_x.ravel(order="F"), normal_y.ravel(order="F")])
    free = np.full(2 * slots * intervals, np.inf)
    lower_x = np.concatenate([grid.lower[robot], floor, -free])
    upper_x = np.concatenate([grid.upper[robot], np.full(intervals, np.inf), free])
    parameters = np.concatenate([
        grid.offset[robot, :, 0], grid.offset[robot, :, 1], grid.direction[robot, :, 0], grid.direction[robot, :, 1],
        parent_at[:, 0], parent_at[:, 1], other_x.ravel(order="F"), other_y.ravel(order="F"),
        radius, [transit_range - NLP_SLACK, max_speed], *node_parameters,
    ])
    solution = solve(
        builder, shape, x0=x0, parameters=parameters,
        lower_x=lower_x, upper_x=upper_x, max_iterations=max_iterations,
    )
    if isinstance(solution, str):
        return SolveFailure(reason=solution, stage=f"decomposed: robot {robot}")
    progress[robot] = solution.x[: intervals + 1]
    durations[:] = solution.x[intervals + 1 : 2 * intervals + 1]
    return None
