"""The paper's tree decomposition of the timing problem (section II-D).

"The initial pair is so chosen that it contains the robot with maximum number of
links": solve that robot and its best-linked neighbour jointly, then add the other
robots one at a time in breadth-first order, each linked to its already solved
tree neighbour, "with these trajectories as the inputs".

Every robot uses the same knot grid as the joint NLP. A solved robot keeps its
knot positions; later solves may only stretch the knot durations h_k, which keeps
all earlier links (their knot distances do not change, so convexity still holds)
and bounds h_k from below by the solved robots' speed limits.
"""

from __future__ import annotations

from collections import deque

import casadi as ca
import numpy as np

from core.types import Edges, Points2D
from trajopt.ipopt import Problem, solve
from trajopt.nlp import (
    NLP_SLACK,
    grid_trajectory,
    separating_guess,
    slot_count,
    solve_joint_state,
    speed_bound_durations,
)
from trajopt.paths import KnotGrid, knot_grid, path_distances
from trajopt.types import SolveFailure, Trajectory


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
    intervals, slots = shape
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
    # its link to the solved parent stays within range at the inner knots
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
    g = ca.vertcat(*constraints)
    return Problem(
        x=ca.vertcat(progress, duration, ca.vec(normal_x), ca.vec(normal_y)),
        p=ca.vertcat(
            offset_x, offset_y, direction_x, direction_y, parent_x, parent_y,
            ca.vec(other_x), ca.vec(other_y), radius, transit_range, max_speed,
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
) -> Trajectory | SolveFailure:
    """Solve the hub pair, then each further robot given the solved ones (paper II-D).

    Arguments as ``nlp.solve_joint``. Costs N - 1 small NLP solves.
    """
    robots = len(paths)
    grid = knot_grid(paths, intervals, assignment)
    order = solve_order(robots, tree_edges)
    near = path_distances(paths) < min_separation * (1.0 + 1e-9)
    progress = grid.guess.copy()
    durations = np.zeros(intervals)
    solved: list[int] = []
    position = grid.points(progress)  # (M + 1, N, 2), updated as robots are solved

    for index, (robot, parent) in enumerate(order):
        if parent < 0 and index + 1 < len(order) and order[index + 1][1] == robot:
            continue  # a hub is solved together with its partner, below
        if parent < 0:  # a robot without links: as fast as it may
            solved.append(robot)
            durations = np.maximum(durations, speed_bound_durations(grid.guess[[robot]], max_speed))
            continue
        if parent not in solved:  # the first pair: the joint NLP on two robots
            pair = [parent, robot]
            result = solve_joint_state(
                [paths[parent], paths[robot]], np.array([[0, 1]]), transit_range=transit_range,
                max_speed=max_speed, min_separation=min_separation, intervals=intervals,
                assignment=assignment, max_iterations=max_iterations,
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
            max_iterations=max_iterations,
        )
        if failure is not None:
            return failure
        solved.append(robot)
        position = grid.points(progress)

    return grid_trajectory(grid, progress, durations, paths)


def _progress_of(grid: KnotGrid, robot: int, points: np.ndarray) -> np.ndarray:
    """Arc-length progress of ``(M + 1, 2)`` knot points on the robot's grid lines."""
    along = np.sum((points - grid.offset[robot]) * grid.direction[robot], axis=1)
    return np.clip(along, grid.lower[robot], grid.upper[robot])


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
) -> SolveFailure | None:
    """Solve one robot against its solved parent; updates progress and durations in place."""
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
    x0 = np.concatenate([grid.guess[robot], start_durations, normal_x.ravel(order="F"), normal_y.ravel(order="F")])
    free = np.full(2 * slots * intervals, np.inf)
    lower_x = np.concatenate([grid.lower[robot], floor, -free])
    upper_x = np.concatenate([grid.upper[robot], np.full(intervals, np.inf), free])
    parameters = np.concatenate([
        grid.offset[robot, :, 0], grid.offset[robot, :, 1], grid.direction[robot, :, 0], grid.direction[robot, :, 1],
        position[:, parent, 0], position[:, parent, 1], other_x.ravel(order="F"), other_y.ravel(order="F"),
        radius, [transit_range - NLP_SLACK, max_speed],
    ])
    solution = solve(
        _child_problem, (intervals, slots), x0=x0, parameters=parameters,
        lower_x=lower_x, upper_x=upper_x, max_iterations=max_iterations,
    )
    if isinstance(solution, str):
        return SolveFailure(reason=solution, stage=f"decomposed: robot {robot}")
    progress[robot] = solution.x[: intervals + 1]
    durations[:] = solution.x[intervals + 1 : 2 * intervals + 1]
    return None

