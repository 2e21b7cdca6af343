"""Independent check of a trajectory: sampled, shares no code with the NLPs.

Samples are every knot time plus a uniform grid of ``step``. The knots make the
largest edge distance exact for piecewise-linear motion (the distance is convex
between knots). Between two samples, two robots at most max_speed each change
their distance by at most ``2 * max_speed * step / 2``, so the smallest separation
is at most ``max_speed * step`` below the sampled one.

Given a comm model (``core.comm``), the check also asks the model itself, at every
sample, whether each tree link still holds: the NLPs keep only the smooth distance
bound, which every model needs but which proves a link only for the disc.

Given nodes with a given motion (``NodeMotion``: a base station), each robot-node link
is checked at the same samples. A node moves linearly over the move, so the distance is
convex between the robot's knots and the knot samples make the largest one exact; the
move must not outlast the nodes' ``horizon``.
"""

from __future__ import annotations

import numpy as np

from core.comm import CommModel
from core.types import Edges
from trajopt.types import NodeMotion, Trajectory, TrajectoryCheck

DEFAULT_SAMPLES = 500
"""Uniform samples over the duration when no step is given."""


def check_trajectory(
    trajectory: Trajectory,
    tree_edges: Edges,
    *,
    transit_range: float,
    min_separation: float,
    step: float | None = None,
    max_speed: float | None = None,
    tolerance: float = 1e-6,
    model: CommModel | None = None,
    nodes: NodeMotion | None = None,
) -> TrajectoryCheck:
    """Sample ``trajectory`` finely and report its worst link, separation and speed.

    Args:
        trajectory: the motion to check.
        tree_edges: ``(E, 2)`` robot pairs that must stay within transit_range.
        transit_range: largest allowed edge distance [map units].
        min_separation: smallest allowed distance of any two robots [map units].
        step: sample spacing [s]; None means duration / 500.
        max_speed: when given, ok also needs every robot speed <= max_speed [map units/s].
        tolerance: slack on distances [map units] and speeds [map units/s].
        model: when given, ok also needs every tree link that holds under the model at
            the start to hold at every sample; a link that starts broken (tracking
            error) is left to the distance bound, which keeps it from growing.
        nodes: when given, ok also needs every robot-node link within transit_range
            (or the nodes' own ``transit_range``) throughout, and a duration within the
            nodes' horizon; a link beyond that counts toward ``max_edge`` (``worst_edge``
            then names the node as vertex ``N + k``).

    Returns:
        The worst values seen and where they happened.
    """
    duration = trajectory.duration
    spacing = step if step is not None else duration / DEFAULT_SAMPLES
    uniform = np.arange(0.0, duration, spacing) if duration > 0.0 and spacing > 0.0 else np.zeros(0)
    times = np.unique(np.concatenate([trajectory.times, uniform, [duration]]))
    positions = trajectory.positions_at(times)  # (S, N, 2)
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)

    # ---- tree links ----
    if len(edges):
        edge_distance = np.linalg.norm(positions[:, edges[:, 0]] - positions[:, edges[:, 1]], axis=-1)
        sample, edge = np.unravel_index(np.argmax(edge_distance), edge_distance.shape)
        max_edge, worst_edge = float(edge_distance[sample, edge]), (int(edges[edge, 0]), int(edges[edge, 1]))
        worst_edge_time = float(times[sample])
    else:
        max_edge, worst_edge, worst_edge_time = 0.0, None, 0.0

    # ---- links to the nodes whose motion is given ----
    late = False
    if nodes is not None and len(nodes.edges):
        late = duration > nodes.horizon + tolerance
        node_distance = nodes.link_lengths(trajectory, times)
        late = late or bool(node_distance.max() > nodes.limit(transit_range) + tolerance)
        sample, edge = np.unravel_index(np.argmax(node_distance), node_distance.shape)
        if node_distance[sample, edge] > max_edge and node_distance[sample, edge] > nodes.limit(transit_range):
            max_edge = float(node_distance[sample, edge])
            robot, node = nodes.edges[edge].tolist()
            worst_edge, worst_edge_time = (int(robot), trajectory.robots + int(node)), float(times[sample])

    # ---- every tree link that holds at the start holds throughout, under the model itself ----
    broken_link = None
    if model is not None and len(edges):
        linked = model.linked(positions[:, edges[:, 0]].reshape(-1, 2), positions[:, edges[:, 1]].reshape(-1, 2))
        linked = linked.reshape(len(times), len(edges))
        dropped = np.flatnonzero(linked[0] & ~linked.all(axis=0))
        if len(dropped):
            broken_link = (int(edges[dropped[0], 0]), int(edges[dropped[0], 1]))

    # ---- separation of every pair ----
    first, second = np.triu_indices(trajectory.robots, k=1)
    if len(first):
        pair_distance = np.linalg.norm(positions[:, first] - positions[:, second], axis=-1)
        sample, pair = np.unravel_index(np.argmin(pair_distance), pair_distance.shape)
        closest, closest_pair = float(pair_distance[sample, pair]), (int(first[pair]), int(second[pair]))
        closest_time = float(times[sample])
    else:
        closest, closest_pair, closest_time = float("inf"), None, 0.0

    # ---- speed, exact for piecewise-linear motion ----
    span = np.diff(trajectory.times)
    moved = np.linalg.norm(np.diff(trajectory.positions, axis=0), axis=-1)
    moving = span > 0.0
    speed = float(np.max(moved[moving] / span[moving, None])) if np.any(moving) else 0.0
    jumps = bool(np.any(moved[~moving] > tolerance))  # a zero-time interval must not move

    ok = max_edge <= transit_range + tolerance and closest >= min_separation - tolerance and not jumps
    ok = ok and broken_link is None and not late
    if max_speed is not None:
        ok = ok and speed <= max_speed * (1.0 + tolerance) + tolerance
    return TrajectoryCheck(
        max_edge=max_edge,
        closest_distance=closest,
        max_speed=float("inf") if jumps else speed,
        ok=bool(ok),
        worst_edge=worst_edge,
        worst_edge_time=worst_edge_time,
        closest_pair=closest_pair,
        closest_time=closest_time,
        broken_link=broken_link,
    )


def path_deviation(trajectory: Trajectory, paths: list[np.ndarray], step: float | None = None) -> float:
    """Largest distance of any robot from its own polyline over the trajectory [map units]."""
    duration = trajectory.duration
    spacing = step if step is not None else max(duration, 1e-9) / DEFAULT_SAMPLES
    times = np.unique(np.concatenate([trajectory.times, np.arange(0.0, duration, spacing), [duration]]))
    positions = trajectory.positions_at(times)
    worst = 0.0
    for robot, raw in enumerate(paths):  # per robot: N is small
        path = np.asarray(raw, dtype=float).reshape(-1, 2)
        start, end = (path[:-1], path[1:]) if len(path) > 1 else (path, path)
        point = positions[:, robot, None, :]
        along = end - start
        squared = np.sum(along * along, axis=-1)
        fraction = np.clip(np.sum((point - start) * along, axis=-1) / np.where(squared > 0, squared, 1.0), 0, 1)
        distance = np.linalg.norm(point - start - fraction[..., None] * along, axis=-1).min(axis=1)
        worst = max(worst, float(distance.max()))
    return worst
