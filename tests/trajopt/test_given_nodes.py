"""Nodes with a given motion in trajopt (issue #16): a base station on its schedule.

Whatever ``plan_motion`` returns keeps every robot-node link within range at every
instant (checked here densely and independently of ``check_trajectory``) and never
outlasts the node's horizon; a solvable case is solved by the NLP, not by a fallback.
"""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from trajopt import NodeMotion, Trajectory, TrajOptConfig, check_trajectory, plan_motion, solve_decomposed

TRANSIT = 20.0
SPEED = 9.5
SEPARATION = 5.0


def _dense_node_links(trajectory, nodes: NodeMotion) -> float:
    times = np.linspace(0.0, trajectory.duration, 2001)
    robots = trajectory.positions_at(times)[:, nodes.edges[:, 0]]
    where = nodes.origins[nodes.edges[:, 1]][None] + times[:, None, None] * nodes.velocities[nodes.edges[:, 1]][None]
    return float(np.linalg.norm(robots - where, axis=-1).max())


def test_a_robot_keeps_up_with_a_node_that_drives_away():
    starts = np.array([[10.0, 0.0], [28.0, 0.0]])
    paths = [np.array([[10.0, 0.0], [25.0, 5.0]]), np.array([[28.0, 0.0], [43.0, 0.0]])]
    nodes = NodeMotion(np.array([[0.0, 0.0]]), np.array([[3.0, 0.0]]), np.array([[0, 0]]), horizon=10.0)
    motion = plan_motion(starts, paths, np.array([[0, 1]]), transit_range=TRANSIT, max_speed=SPEED,
                         min_separation=SEPARATION, nodes=nodes)  # fmt: skip
    assert motion.method == "joint" and motion.failure is None
    # r0 may arrive only once the node is within range of its target: 25 - sqrt(400 - 25) = 5.64 at 3/s
    assert motion.trajectory.duration >= (25.0 - np.sqrt(TRANSIT**2 - 25.0)) / 3.0 - 1e-3
    assert _dense_node_links(motion.trajectory, nodes) <= TRANSIT + 1e-6
    # without the node the pack would leave as fast as it can, and the link would break
    free = plan_motion(starts, paths, np.array([[0, 1]]), transit_range=TRANSIT, max_speed=SPEED,
                       min_separation=SEPARATION)  # fmt: skip
    assert _dense_node_links(free.trajectory, nodes) > TRANSIT


def test_a_move_never_outlasts_the_horizon():
    starts = np.array([[10.0, 0.0], [28.0, 0.0]])
    paths = [np.array([[10.0, 0.0], [25.0, 5.0]]), np.array([[28.0, 0.0], [43.0, 0.0]])]
    nodes = NodeMotion(np.array([[0.0, 0.0]]), np.array([[3.0, 0.0]]), np.array([[0, 0]]), horizon=1.0)
    motion = plan_motion(starts, paths, np.array([[0, 1]]), transit_range=TRANSIT, max_speed=SPEED,
                         min_separation=SEPARATION, nodes=nodes)  # fmt: skip
    assert motion.method.startswith("fallback") and motion.trajectory.duration <= 1.0 + 1e-9
    assert _dense_node_links(motion.trajectory, nodes) <= TRANSIT + 1e-6


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    speed=st.floats(0.0, 6.0),
    horizon=st.floats(0.5, 8.0),
)
def test_every_motion_keeps_its_node_links_at_every_instant(seed: int, speed: float, horizon: float) -> None:
    rng = np.random.default_rng(seed)
    count = int(rng.integers(1, 4))
    # a chain along x from near the node, each robot hopping a few units
    starts = np.column_stack([8.0 + 12.0 * np.arange(count), rng.uniform(-2.0, 2.0, count)])
    targets = starts + rng.uniform(-6.0, 10.0, (count, 2))
    paths = [np.stack([start, target]) for start, target in zip(starts, targets, strict=True)]
    edges = np.column_stack([np.arange(count - 1), np.arange(1, count)]).astype(np.int64)
    heading = rng.uniform(0, 2 * np.pi)
    nodes = NodeMotion(np.array([[0.0, 0.0]]), speed * np.array([[np.cos(heading), np.sin(heading)]]),
                       np.array([[0, 0]]), horizon=horizon)  # fmt: skip
    motion = plan_motion(starts, paths, edges, transit_range=TRANSIT, max_speed=SPEED,
                         min_separation=SEPARATION, nodes=nodes)  # fmt: skip
    trajectory = motion.trajectory
    assert trajectory.duration <= horizon + 1e-6
    assert _dense_node_links(trajectory, nodes) <= TRANSIT + 1e-6
    verdict = check_trajectory(trajectory, edges, transit_range=TRANSIT, min_separation=SEPARATION - 1e-6,
                               nodes=nodes)  # fmt: skip
    assert verdict.ok, verdict


# ---- the decomposed NLP (paper II-D) holds the links to the nodes too ----

DECOMPOSED = TrajOptConfig(method="decomposed", use_straight=False)


def test_the_decomposed_nlp_keeps_up_with_a_node_that_drives_away():
    starts = np.array([[10.0, 0.0], [28.0, 0.0]])
    paths = [np.array([[10.0, 0.0], [25.0, 5.0]]), np.array([[28.0, 0.0], [43.0, 0.0]])]
    nodes = NodeMotion(np.array([[0.0, 0.0]]), np.array([[3.0, 0.0]]), np.array([[0, 0]]), horizon=10.0)
    motion = plan_motion(starts, paths, np.array([[0, 1]]), transit_range=TRANSIT, max_speed=SPEED,
                         min_separation=SEPARATION, nodes=nodes, config=DECOMPOSED)  # fmt: skip
    assert motion.method == "decomposed" and motion.failure is None
    assert motion.trajectory.duration >= (25.0 - np.sqrt(TRANSIT**2 - 25.0)) / 3.0 - 1e-3
    assert _dense_node_links(motion.trajectory, nodes) <= TRANSIT + 1e-6


def test_a_later_robot_of_the_decomposition_holds_its_node_link_and_the_earlier_ones_keep_theirs():
    # a chain r0 - r1 - r2 whose hub pair is (r1, r0); r2 and r0 each link to a node that drives on
    paths = [np.array([[10.0, 0.0], [22.0, 4.0]]), np.array([[25.0, 0.0], [38.0, 0.0]]),
             np.array([[40.0, 0.0], [46.0, 3.0], [52.0, 4.0]])]  # fmt: skip
    nodes = NodeMotion(np.array([[0.0, 0.0], [30.0, -12.0]]), np.array([[2.0, 0.0], [2.5, 0.0]]),
                       np.array([[0, 0], [2, 1]]), horizon=12.0)  # fmt: skip
    edges = np.array([[1, 0], [1, 2]])
    solved = solve_decomposed(paths, edges, transit_range=TRANSIT, max_speed=SPEED, min_separation=SEPARATION,
                              intervals=4, nodes=nodes)  # fmt: skip
    assert isinstance(solved, Trajectory)
    assert _dense_node_links(solved, nodes) <= TRANSIT + 1e-6 and solved.duration <= 12.0 + 1e-9
    assert check_trajectory(solved, edges, transit_range=TRANSIT, min_separation=SEPARATION - 1e-6, nodes=nodes).ok
    # the same solve blind to the nodes hurries and leaves the node behind
    blind = solve_decomposed(paths, edges, transit_range=TRANSIT, max_speed=SPEED, min_separation=SEPARATION,
                             intervals=4)  # fmt: skip
    assert isinstance(blind, Trajectory) and _dense_node_links(blind, nodes) > TRANSIT


def test_robots_linked_only_through_the_node_are_each_solved_with_their_link():
    # a forest: two robots that reach each other only through a fixed base between them
    paths = [np.array([[-15.0, 0.0], [-10.0, 10.0], [-18.0, 8.0]]), np.array([[15.0, 0.0], [12.0, -9.0]])]
    nodes = NodeMotion(np.array([[0.0, 0.0]]), np.zeros((1, 2)), np.array([[0, 0], [1, 0]]))
    solved = solve_decomposed(paths, np.empty((0, 2), dtype=np.int64), transit_range=TRANSIT, max_speed=SPEED,
                              min_separation=SEPARATION, intervals=4, nodes=nodes)  # fmt: skip
    assert isinstance(solved, Trajectory) and _dense_node_links(solved, nodes) <= TRANSIT + 1e-6


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), speed=st.floats(0.0, 6.0), horizon=st.floats(0.5, 8.0))
def test_a_decomposed_solve_keeps_every_node_link_or_fails(seed: int, speed: float, horizon: float) -> None:
    rng = np.random.default_rng(seed)
    count = int(rng.integers(2, 5))
    starts = np.column_stack([8.0 + 12.0 * np.arange(count), rng.uniform(-2.0, 2.0, count)])
    targets = starts + rng.uniform(-6.0, 10.0, (count, 2))
    paths = [np.stack([start, target]) for start, target in zip(starts, targets, strict=True)]
    edges = np.column_stack([np.arange(count - 1), np.arange(1, count)]).astype(np.int64)
    # what plan_motion checks before it solves: the targets linked and apart
    assume(np.linalg.norm(targets[1:] - targets[:-1], axis=1).max() <= TRANSIT)
    assume(np.linalg.norm(targets[:, None] - targets[None], axis=2)[np.triu_indices(count, 1)].min() >= SEPARATION)
    heading = rng.uniform(0, 2 * np.pi)
    linked = int(rng.integers(0, count))  # the robot linked to the node need not be the hub's
    nodes = NodeMotion(starts[[linked]] - [8.0, 0.0], speed * np.array([[np.cos(heading), np.sin(heading)]]),
                       np.array([[linked, 0]]), horizon=horizon)  # fmt: skip
    solved = solve_decomposed(paths, edges, transit_range=TRANSIT, max_speed=SPEED, min_separation=SEPARATION,
                              intervals=4, nodes=nodes)  # fmt: skip
    if isinstance(solved, Trajectory):
        assert solved.duration <= horizon + 1e-6
        assert _dense_node_links(solved, nodes) <= TRANSIT + 1e-5
        verdict = check_trajectory(solved, edges, transit_range=TRANSIT + 1e-6, min_separation=SEPARATION - 1e-6,
                                   nodes=nodes)  # fmt: skip
        assert verdict.ok, verdict
