"""Fallbacks that are connected by construction, for when the NLP gives no plan.

``connected_prefix``: the synchronous schedule (every robot at constant speed
along its own path, all arriving at once), cut at the first instant a tree link
would leave range or two robots would come too close. Between the schedule's
knots every robot moves linearly, so each edge distance and each pair distance is
a quadratic in time there; the cut is the exact first root, found in closed form,
not by sampling. The pack stops part way, connected, and the caller replans. Given
a comm model, the prefix also ends before the first sampled instant at which the
model drops a tree link (only a model stricter than the distance bound ever does).

Given nodes whose motion is given (``NodeMotion``: a base station), the prefix also ends
before the first instant a robot-node link leaves range, found in closed form the same
way (robot and node both move linearly between the schedule's knots), and no later than
the nodes' ``horizon``.

``halt``: every robot stays at its start; connected whenever the starts are (a moving
node is the caller's concern: a halt lasts no time).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.comm import CommModel
from core.types import Edges, Points2D
from trajopt.paths import synchronous_trajectory
from trajopt.types import NodeMotion, Trajectory

_CUT_BACKOFF = 1e-9
"""Fraction of an interval the cut keeps clear of the exact first violation."""


def halt(starts: Points2D) -> Trajectory:
    """Every robot stays where it is (duration 0)."""
    return Trajectory(np.zeros(1), np.asarray(starts, dtype=float)[None].copy())


def _first_exit(start: npt.NDArray[np.float64], end: npt.NDArray[np.float64], limit: float) -> npt.NDArray[np.float64]:
    """Per row, first fraction in [0, 1] where ``|start + f (end - start)| > limit``, else inf."""
    along = end - start
    a = np.sum(along * along, axis=-1)
    b = 2.0 * np.sum(start * along, axis=-1)
    c = np.sum(start * start, axis=-1) - limit**2
    discriminant = np.maximum(b * b - 4.0 * a * c, 0.0)
    root = (-b + np.sqrt(discriminant)) / np.where(a > 0.0, 2.0 * a, 1.0)  # larger root: leaving the disc
    leaves = (a > 0.0) & (np.sum(end * end, axis=-1) > limit**2)
    return np.where(leaves, np.clip(root, 0.0, 1.0), np.inf)


def _first_entry(start: npt.NDArray[np.float64], end: npt.NDArray[np.float64], limit: float) -> npt.NDArray[np.float64]:
    """Per row, first fraction in [0, 1] where ``|start + f (end - start)| < limit``, else inf."""
    along = end - start
    a = np.sum(along * along, axis=-1)
    b = 2.0 * np.sum(start * along, axis=-1)
    c = np.sum(start * start, axis=-1) - limit**2
    discriminant = b * b - 4.0 * a * c
    root = (-b - np.sqrt(np.maximum(discriminant, 0.0))) / np.where(a > 0.0, 2.0 * a, 1.0)  # smaller root: entering
    enters = (a > 0.0) & (discriminant > 0.0) & (root < 1.0) & (-b / np.where(a > 0.0, 2.0 * a, 1.0) > 0.0)
    return np.where(enters, np.clip(root, 0.0, 1.0), np.inf)


def connected_prefix(
    paths: list[Points2D],
    tree_edges: Edges,
    *,
    transit_range: float,
    max_speed: float,
    min_separation: float,
    model: CommModel | None = None,
    nodes: NodeMotion | None = None,
) -> Trajectory:
    """The longest prefix of the synchronous schedule that stays connected and separated.

    Assumes the starts are connected and separated; returns a duration-0 trajectory
    when the very first motion would break that. Given a comm model, the prefix is also
    cut before the first of ``MODEL_SAMPLES`` sampled instants at which the model drops a
    tree link that held at the start (the disc never does below R_c: its cut is the
    exact one above).
    """
    prefix = _distance_prefix(paths, tree_edges, transit_range, max_speed, min_separation)
    if nodes is not None and len(nodes.edges):
        prefix = _node_prefix(prefix, nodes, nodes.limit(transit_range))
    return prefix if model is None else _model_prefix(prefix, tree_edges, model)


def _cut(trajectory: Trajectory, stop: float) -> Trajectory:
    kept = trajectory.times[trajectory.times < stop]
    cut = np.concatenate([kept, [stop]])
    return Trajectory(cut, trajectory.positions_at(cut))


def _node_prefix(trajectory: Trajectory, nodes: NodeMotion, transit_range: float) -> Trajectory:
    """``trajectory`` cut exactly before its first robot-node link beyond ``transit_range``,
    and at the nodes' horizon."""
    if trajectory.duration > nodes.horizon:
        trajectory = _cut(trajectory, nodes.horizon)
    robots, targets = nodes.edges[:, 0], nodes.edges[:, 1]
    times = trajectory.times
    for interval in range(len(times) - 1):
        span = times[interval + 1] - times[interval]
        if span <= 0.0:
            continue
        ends = times[interval : interval + 2]
        here = trajectory.positions[interval, robots] - nodes.positions_at(ends[:1])[0, targets]
        there = trajectory.positions[interval + 1, robots] - nodes.positions_at(ends[1:])[0, targets]
        cut = np.min(_first_exit(here, there, transit_range), initial=np.inf)
        if np.isfinite(cut):
            return _cut(trajectory, times[interval] + max(0.0, cut - _CUT_BACKOFF) * span)
    return trajectory


MODEL_SAMPLES = 500
"""Instants at which a prefix is checked under the comm model (as ``check.DEFAULT_SAMPLES``)."""


def _model_prefix(trajectory: Trajectory, tree_edges: Edges, model: CommModel) -> Trajectory:
    """``trajectory`` cut at the last sample before the model drops a tree link that held at the start."""
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    if trajectory.duration <= 0.0 or len(edges) == 0:
        return trajectory
    times = np.unique(np.concatenate([trajectory.times, np.linspace(0.0, trajectory.duration, MODEL_SAMPLES)]))
    positions = trajectory.positions_at(times)
    linked = model.linked(positions[:, edges[:, 0]].reshape(-1, 2), positions[:, edges[:, 1]].reshape(-1, 2))
    dropped = np.flatnonzero((~linked.reshape(len(times), len(edges)) & linked[: len(edges)]).any(axis=1))
    if len(dropped) == 0:
        return trajectory
    stop = times[dropped[0] - 1]  # the sample before; sample 0 holds every link it is asked about
    kept = trajectory.times[trajectory.times < stop]
    cut = np.concatenate([kept, [stop]])
    return Trajectory(cut, trajectory.positions_at(cut))


def _distance_prefix(
    paths: list[Points2D], tree_edges: Edges, transit_range: float, max_speed: float, min_separation: float
) -> Trajectory:
    """The synchronous schedule cut exactly before its first link beyond ``transit_range`` or near miss."""
    schedule = synchronous_trajectory(paths, max_speed)
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    first, second = np.triu_indices(schedule.robots, k=1)
    for interval in range(len(schedule.times) - 1):  # a few knots per robot corner
        here, there = schedule.positions[interval], schedule.positions[interval + 1]
        cut = min(
            np.min(_first_exit(here[edges[:, 0]] - here[edges[:, 1]], there[edges[:, 0]] - there[edges[:, 1]],
                               transit_range), initial=np.inf),
            np.min(_first_entry(here[first] - here[second], there[first] - there[second], min_separation),
                   initial=np.inf),
        )
        if np.isfinite(cut):
            fraction = max(0.0, cut - _CUT_BACKOFF)
            start_time, span = schedule.times[interval], schedule.times[interval + 1] - schedule.times[interval]
            stop = here + fraction * (there - here)
            times = np.concatenate([schedule.times[: interval + 1], [start_time + fraction * span]])
            positions = np.concatenate([schedule.positions[: interval + 1], stop[None]])
            return Trajectory(times, positions)
    return schedule
