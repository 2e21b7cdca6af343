"""The liveness fallback's frontier goals and the chain that convoys to one (``planner/rewind.py``).

The fallback's convoy phase heads for the reachable frontier goal nearest to any robot that it
has not tried on this map, until the goal's neighbourhood stops being frontier; the chain keeps
the order it had at the last call while every gap of it stays within the transit range, so the
robots do not swap places behind the head. These functions keep no state: ``Rewind`` keeps the
tried goals and the kept order and passes them in.
"""

from __future__ import annotations

import numpy as np

from core.polyline import path_length
from core.types import Point2D, Points2D
from planner.convoy import LINK_SLACK, Chain, best_chain, robot_distances, robot_path
from planner.frontier import frontier_goals
from planner.goal import GOAL_FRONTIER_RADIUS
from planner.paths import SourceDistances
from planner.round import Round

TRIED_RADIUS = 2.0
"""A frontier goal this close to a tried one counts as tried [map units]."""


def nearest_goal(round_: Round, sensing_range: float, min_frontier_cells: int, tried: list[Point2D]) -> Point2D | None:
    """The reachable frontier goal nearest to any robot, not within ``TRIED_RADIUS`` of a ``tried`` one."""
    goals = frontier_goals(round_.belief, round_.roadmap, sensing_range, min_frontier_cells)
    if len(goals.points) == 0:
        return None
    distance, _ = round_.distances.to_all(goals.points)
    nearest = distance.min(axis=0)
    for index in np.argsort(nearest, kind="stable"):
        point = goals.points[index]
        if not np.isfinite(nearest[index]):
            break
        if all(np.linalg.norm(point - done) > TRIED_RADIUS for done in tried):
            return np.array(point, copy=True)
    return None


def reachable(round_: Round, goal: Point2D) -> bool:
    """Whether some robot has a known path to ``goal``."""
    return bool(np.isfinite(round_.distances.to_all(np.asarray(goal).reshape(1, 2))[0]).any())


def explored(round_: Round, goal: Point2D) -> bool:
    """The goal's neighbourhood is no longer frontier (``goal.py``'s test)."""
    rows, cols = np.floor(np.asarray(goal)[::-1]).astype(int)
    near = round_.belief.frontier_mask()[
        max(rows - GOAL_FRONTIER_RADIUS, 0) : rows + GOAL_FRONTIER_RADIUS + 1,
        max(cols - GOAL_FRONTIER_RADIUS, 0) : cols + GOAL_FRONTIER_RADIUS + 1,
    ]
    return not near.any()


def convoy_chain(round_: Round, goal: Point2D, order: list[int] | None, transit_range: float) -> Chain | None:
    """The convoy's chain in its kept ``order`` (head first) if it still holds, else the best one
    headed by the robot nearest to ``goal``; None if none strings every robot (the pack is not sound)."""
    positions = round_.positions
    if order is not None:
        kept = ordered_chain(positions, round_.distances, order, goal, transit_range)
        if kept is not None:
            return kept
    to_goal, _ = round_.distances.to_all(np.asarray(goal).reshape(1, 2))
    leader = int(np.argmin(to_goal[:, 0]))
    chain = best_chain(positions, round_.distances, leader, goal, transit_range)
    return None if chain.left_out else chain


def ordered_chain(
    positions: Points2D, distances: SourceDistances, order: list[int], goal: Point2D, transit_range: float
) -> Chain | None:
    """The chain of ``order`` (head first) toward ``goal``, or None if a gap exceeds ``transit_range``
    or the head has no route."""
    goal = np.asarray(goal, dtype=np.float64)
    distance, via = distances.to(order[0], goal.reshape(1, 2))
    if not np.isfinite(distance[0]):
        return None
    between, between_via, launch = robot_distances(positions, distances)
    if any(between[order[k], order[k - 1]] > transit_range + LINK_SLACK for k in range(1, len(order))):
        return None
    trails = [distances.path(order[0], goal, int(via[0]))]
    gaps = [0.0]
    for k in range(1, len(order)):
        connector = robot_path(distances, order[k], positions, launch, between_via, order[k - 1])
        trails.append(np.concatenate([connector, trails[-1][1:]]))
        gaps.append(float(path_length(connector)))
    return Chain(list(order), trails, gaps, [])
