"""plan_motion end to end: the paper's straight case, detours, failures, warm starts."""

from __future__ import annotations

import ast
import pathlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajopt import (
    SolveFailure,
    Trajectory,
    TrajOptConfig,
    check_trajectory,
    path_deviation,
    plan_motion,
    solve_decomposed,
    solve_joint,
    solve_straight,
    straight_closed_form,
    synchronous_trajectory,
)
from trajopt.random_problems import random_move

TRANSIT_RANGE, MAX_SPEED, SEPARATION = 35.0, 1.0, 2.0
LIMITS = dict(transit_range=TRANSIT_RANGE, max_speed=MAX_SPEED, min_separation=SEPARATION)
ONE_EDGE = np.array([[0, 1]])


def check(trajectory: Trajectory, edges: np.ndarray, transit_range: float = TRANSIT_RANGE):
    return check_trajectory(
        trajectory, edges, transit_range=transit_range, min_separation=SEPARATION, max_speed=MAX_SPEED
    )


def straight_paths(starts: np.ndarray, targets: np.ndarray) -> list[np.ndarray]:
    return [np.stack([start, target]) for start, target in zip(starts, targets, strict=True)]


# ---- the paper's straight-line case, eqs. (1)-(4) ----


def test_two_robots_straight_meets_closed_form_and_stays_linked() -> None:
    starts = np.array([[0.0, 0.0], [30.0, 0.0]])
    targets = np.array([[20.0, 10.0], [45.0, 25.0]])
    result = solve_straight(starts, targets, ONE_EDGE, transit_range=TRANSIT_RANGE, max_speed=MAX_SPEED)
    assert isinstance(result, Trajectory)
    assert result.duration == pytest.approx(straight_closed_form(starts, targets, MAX_SPEED), rel=1e-6)
    assert result.duration == pytest.approx(np.hypot(15.0, 25.0), rel=1e-6)
    verdict = check(result, ONE_EDGE)
    assert verdict.ok and verdict.max_edge <= TRANSIT_RANGE

    plan = plan_motion(starts, straight_paths(starts, targets), ONE_EDGE, **LIMITS)
    assert plan.method == "straight" and plan.failure is None
    assert plan.trajectory.duration == pytest.approx(np.hypot(15.0, 25.0), rel=1e-6)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1))
def test_fourteen_robots_random_straight_moves_stay_connected(seed: int) -> None:
    move = random_move(14, 1, np.random.default_rng(seed))
    plan = plan_motion(move.starts, move.paths, move.tree_edges, **LIMITS)
    assert plan.failure is None, plan.failure
    assert plan.method in ("straight", "joint")
    verdict = check(plan.trajectory, move.tree_edges)
    assert verdict.ok, verdict
    assert np.allclose(plan.trajectory.positions[-1], move.targets)
    assert path_deviation(plan.trajectory, move.paths) < 1e-6
    if plan.method == "straight":
        assert plan.trajectory.duration == pytest.approx(straight_closed_form(move.starts, move.targets, MAX_SPEED))


# ---- polylines: a detour around an obstacle ----

DETOUR_RANGE = 31.0
DETOUR_PATHS = [
    np.array([[0.0, 0.0], [40.0, 0.0]]),  # straight along the bottom
    np.array([[0.0, 5.0], [0.0, 30.0], [40.0, 30.0], [40.0, 5.0]]),  # up, over the obstacle, down
]


def test_detour_naive_synchronous_motion_breaks_the_link() -> None:
    naive = synchronous_trajectory(DETOUR_PATHS, MAX_SPEED)
    verdict = check(naive, ONE_EDGE, transit_range=DETOUR_RANGE)
    assert not verdict.ok and verdict.max_edge > DETOUR_RANGE


@pytest.mark.parametrize("method", ["joint", "decomposed"])
def test_detour_optimised_timing_keeps_the_link(method: str) -> None:
    starts = np.array([path[0] for path in DETOUR_PATHS])
    plan = plan_motion(
        starts, DETOUR_PATHS, ONE_EDGE, transit_range=DETOUR_RANGE, max_speed=MAX_SPEED,
        min_separation=SEPARATION, config=TrajOptConfig(method=method),
    )
    assert plan.method == method and plan.failure is None
    verdict = check(plan.trajectory, ONE_EDGE, transit_range=DETOUR_RANGE)
    assert verdict.ok and verdict.max_edge <= DETOUR_RANGE + 1e-6
    assert path_deviation(plan.trajectory, DETOUR_PATHS) < 1e-6
    # the long way round (90 units) at full speed is the best any timing can do
    assert plan.trajectory.duration == pytest.approx(90.0, rel=1e-4)


# ---- failures: typed, then a fallback that stays connected ----


def test_unconnected_targets_give_a_typed_failure_and_a_connected_prefix() -> None:
    starts = np.array([[0.0, 0.0], [10.0, 0.0]])
    targets = np.array([[0.0, 0.0], [60.0, 0.0]])
    plan = plan_motion(starts, straight_paths(starts, targets), ONE_EDGE, **LIMITS)
    assert isinstance(plan.failure, SolveFailure)
    assert plan.failure.stage == "input" and "targets not connected" in plan.failure.reason
    assert plan.method == "fallback:prefix"
    verdict = check(plan.trajectory, ONE_EDGE)
    assert verdict.ok and verdict.max_edge == pytest.approx(TRANSIT_RANGE, abs=1e-6)  # went as far as the link allows


def test_impossible_transit_fails_in_the_nlp_then_falls_back_connected() -> None:
    # the targets are connected, but robot 1 must go out of range and back
    paths = [np.array([[0.0, 0.0]]), np.array([[0.0, 5.0], [0.0, 80.0], [5.0, 80.0], [5.0, 5.0]])]
    starts = np.array([[0.0, 0.0], [0.0, 5.0]])
    for method in ("joint", "decomposed"):
        plan = plan_motion(starts, paths, ONE_EDGE, **LIMITS, config=TrajOptConfig(method=method))
        assert plan.failure is not None and plan.failure.stage == method, plan.failure
        assert plan.method == "fallback:prefix"
        assert plan.trajectory.duration > 0.0
        assert check(plan.trajectory, ONE_EDGE).ok


def test_unconnected_starts_halt() -> None:
    starts = np.array([[0.0, 0.0], [50.0, 0.0]])
    plan = plan_motion(starts, straight_paths(starts, starts + 1.0), ONE_EDGE, **LIMITS)
    assert plan.method == "fallback:halt" and "starts not connected" in plan.failure.reason
    assert plan.trajectory.duration == 0.0 and np.array_equal(plan.trajectory.position(3.0), starts)


def test_colliding_straight_moves_are_desynchronised() -> None:
    # two robots swap sides across each other's path: synchronous motion collides at the centre
    starts = np.array([[0.0, 0.0], [10.0, -10.0]])
    targets = np.array([[20.0, 0.0], [10.0, 10.0]])
    paths = straight_paths(starts, targets)
    assert not check(synchronous_trajectory(paths, MAX_SPEED), ONE_EDGE).ok
    plan = plan_motion(starts, paths, ONE_EDGE, **LIMITS)
    assert plan.method == "joint" and plan.failure is None
    assert check(plan.trajectory, ONE_EDGE).ok


def test_malformed_input_raises_one_line() -> None:
    starts = np.array([[0.0, 0.0], [10.0, 0.0]])
    with pytest.raises(ValueError, match=r"paths\[1\]\[0\]"):
        plan_motion(starts, [starts[:1], np.array([[9.0, 0.0]])], ONE_EDGE, **LIMITS)
    with pytest.raises(ValueError, match="did you mean 'joint'"):
        TrajOptConfig(method="jiont")


# ---- joint vs decomposed, warm starts ----


@pytest.mark.slow
def test_joint_and_decomposed_agree_on_feasibility_and_joint_is_not_slower_to_arrive() -> None:
    rng = np.random.default_rng(7)
    for robots, segments in ((5, 3), (10, 3), (14, 3), (10, 1)):
        move = random_move(robots, segments, rng)
        kwargs = dict(**LIMITS, intervals=2 * segments)
        joint = solve_joint(move.paths, move.tree_edges, **kwargs)
        decomposed = solve_decomposed(move.paths, move.tree_edges, **kwargs)
        assert isinstance(joint, Trajectory) and isinstance(decomposed, Trajectory)
        assert check(joint, move.tree_edges).ok and check(decomposed, move.tree_edges).ok
        assert joint.duration <= decomposed.duration * (1.0 + 1e-6)
    impossible = [np.array([[0.0, 0.0]]), np.array([[0.0, 5.0], [0.0, 80.0], [0.0, 5.0]])]
    assert isinstance(solve_joint(impossible, ONE_EDGE, **LIMITS, intervals=4), SolveFailure)
    assert isinstance(solve_decomposed(impossible, ONE_EDGE, **LIMITS, intervals=4), SolveFailure)


def test_warm_started_resolve_of_a_changed_problem() -> None:
    # Its speed is measured by `python -m bench trajopt`; here, that it gives the cold answer.
    move = random_move(14, 3, np.random.default_rng(3))
    nudged = [np.vstack([path[:-1], path[-1] + 0.3]) for path in move.paths]  # targets moved a little
    config = TrajOptConfig(use_straight=False)
    first = plan_motion(move.starts, move.paths, move.tree_edges, **LIMITS, config=config)
    assert first.method == "joint" and first.solver_state is not None
    cold = plan_motion(move.starts, nudged, move.tree_edges, **LIMITS, config=config)
    warm = plan_motion(move.starts, nudged, move.tree_edges, **LIMITS, config=config, warm_start=first)
    assert cold.method == warm.method == "joint"
    assert check(warm.trajectory, move.tree_edges).ok
    assert warm.trajectory.duration == pytest.approx(cold.trajectory.duration, rel=1e-4)


def test_trajopt_imports_neither_sim_nor_planner() -> None:
    package = pathlib.Path(__file__).resolve().parents[2] / "trajopt"
    for source in package.glob("*.py"):
        for node in ast.walk(ast.parse(source.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.split(".")[0] in ("sim", "planner") for n in names), (source.name, names)
