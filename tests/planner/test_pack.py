"""Algorithms 1-3: invariants of every plan, mode switches, and termination."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from core.polyline import path_length
from planner.belief import FREE, OCCUPIED, BeliefMap
from planner.config import PlannerConfig
from planner.interface import FRONTIER_FAILED, NO_REACHABLE_FRONTIER, PackPlan, Planner, known_planners, make_planner
from planner.pack import PackPlanner
from planner.spec import PackSpec, Ranges
from tests.planner.test_paths import distance_to_cells
from tests.planner.worlds import boxes_world, grid_scan, known_belief, random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
CONFIG = PlannerConfig()
SPREAD = replace(CONFIG, union_gain=True, travel_price="move", hop_gain="pack", keep_formation=True)
"""Issue #11's coverage-speed scoring (``config.py``) all on: it only chooses among admissible candidates,
so every promise of a plan must hold with it too."""
RATE = replace(SPREAD, travel_price="rate", rate_switch=True)
PAPER = replace(CONFIG, union_gain=False, travel_price="path", hop_gain="robot", keep_formation=False, hop_scale=1.0)
"""The paper's scoring of Algorithms 1-2 and its hop of R_c (the default before the tenth session)."""
HOP = replace(PAPER, hop_scale=2.0, hop_rings=True)
"""The paper's scoring with both hop rings (R_c and 2 R_c): every promise must hold with it too."""
GUARD = replace(CONFIG, tether_guard=True)
"""Issue #11's DFS tether guard: it only refuses a fallback, so every promise must hold with it too."""
SWATH = replace(CONFIG, swath_gain="paths")
"""Issue #11's swath scoring (``scoring.py``): it only chooses among admissible candidates."""
CONFIGS = [CONFIG, PAPER, SPREAD, RATE, HOP, GUARD, SWATH]
CONFIG_IDS = ["default", "paper", "spread", "rate", "hop", "guard", "swath"]
INFLATION = SPEC.robot_radius + CONFIG.clearance
SPACING = 2 * SPEC.robot_radius + CONFIG.clearance


def check_plan(plan: PackPlan, positions: np.ndarray, belief: BeliefMap) -> None:
    """Everything a plan promises, whatever the mode; obstacles are the belief's known ones."""
    occupied = belief.cells == OCCUPIED
    count = len(positions)
    edges = plan.tree_edges
    assert edges.shape == (count - 1, 2)
    graph = csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(count, count))
    assert connected_components(graph, directed=False)[0] == 1  # spans every robot
    for points in (plan.targets, positions):
        lengths = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
        assert np.all(lengths <= max(plan.link_range, SPEC.comm_range) + 1e-6)
    target_lengths = np.linalg.norm(plan.targets[edges[:, 0]] - plan.targets[edges[:, 1]], axis=1)
    assert np.all(target_lengths <= plan.link_range + 1e-6)
    moved = np.any(plan.targets != positions, axis=1)
    if moved.any() and occupied.any():
        assert distance_to_cells(plan.targets[moved], occupied).min() >= INFLATION - 1e-6
    gaps = np.linalg.norm(plan.targets[:, None] - plan.targets[None], axis=2) + np.eye(count) * 1e9
    assert gaps.min() >= SPACING - 1e-6
    assert len(plan.paths) == count
    for path, start, target in zip(plan.paths, positions, plan.targets, strict=True):
        assert np.allclose(path[0], start) and np.allclose(path[-1], target)
    m = len(plan.candidates)
    assert plan.candidate_visibility.shape == plan.candidate_metric.shape == plan.candidate_robot.shape == (m,)
    assert plan.candidate_admissible.shape == (m,)


def pack_positions(rng: np.random.Generator, occupied: np.ndarray, count: int, link: float) -> np.ndarray | None:
    """A connected, spaced pack clear of the inflated obstacles, grown robot by robot."""
    size = occupied.shape[0]
    positions = [rng.uniform(20, size - 20, 2)]
    for _ in range(2000):
        if len(positions) == count:
            break
        anchor = positions[rng.integers(len(positions))]
        angle, radius = rng.uniform(0, 2 * np.pi), rng.uniform(SPACING, link)
        point = anchor + radius * np.array([np.cos(angle), np.sin(angle)])
        if not (5 <= point[0] <= size - 5 and 5 <= point[1] <= size - 5):
            continue
        if min(np.linalg.norm(point - p) for p in positions) < SPACING + 0.1:
            continue
        positions.append(point)
    positions = np.array(positions)
    if len(positions) < count or distance_to_cells(positions, occupied).min() < INFLATION + 0.5:
        return None
    return positions


@pytest.mark.parametrize("config", CONFIGS, ids=CONFIG_IDS)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(1, 9), st.floats(0.0, 1.0), st.booleans())
def test_random_configurations_keep_every_promise(config, seed, count, known_share, tight) -> None:
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    link = Ranges.of(CONFIG, SPEC).link_range if tight else SPEC.comm_range
    positions = pack_positions(rng, occupied, count, link)
    assume(positions is not None)
    belief = known_belief(occupied, rng.random(occupied.shape) < known_share)
    planner = PackPlanner(config, SPEC)
    plan = planner.plan(belief, positions)
    check_plan(plan, positions, belief)


@pytest.mark.parametrize("config", CONFIGS, ids=CONFIG_IDS)
def test_explores_a_small_world_with_teleports(config) -> None:
    rng = np.random.default_rng(3)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    occupied[:50, :50] = False
    belief = BeliefMap.empty(160, 160)
    positions = np.array([[20.0, 20.0], [40.0, 20.0], [20.0, 40.0], [40.0, 40.0]])
    planner = PackPlanner(config, SPEC)
    free = ~occupied
    for _ in range(60):
        belief.apply_scan(grid_scan(occupied, positions, SPEC.sensing_range))
        if np.count_nonzero(belief.known & free) / np.count_nonzero(free) >= 0.9:
            break
        plan = planner.plan(belief, positions)
        check_plan(plan, positions, belief)
        positions = plan.targets
    else:
        pytest.fail("did not reach 90% coverage in 60 iterations")


def test_start_robot_has_the_largest_visibility_gain() -> None:
    belief = BeliefMap.empty(200, 200)
    belief.cells[:, :100] = FREE  # the left half is known: nothing to see there
    positions = np.array([[70.0, 100.0], [100.0, 100.0], [130.0, 100.0]])
    plan = PackPlanner(PAPER, SPEC).plan(belief, positions)  # the paper's hop: its own best V
    assert plan.mode == "dfs" and plan.start_robot == 2
    mine = plan.candidate_robot == 2
    chosen = np.flatnonzero(np.all(plan.candidates[mine] == plan.targets[2], axis=1))
    assert len(chosen) == 1
    assert plan.candidate_visibility[mine][chosen[0]] == plan.candidate_visibility[mine].max()
    assert plan.targets[2][0] > 130.0  # toward the unknown


@pytest.mark.parametrize("dash", [False, True])
def test_frontier_mode_when_gains_vanish_and_its_chain_is_connected(dash: bool) -> None:
    occupied = boxes_world(300, 120, [(100, 0, 104, 90)])
    known = np.zeros(occupied.shape, dtype=bool)
    known[:, :260] = True  # the unknown is a strip at the far right, behind a wall
    belief = known_belief(occupied, known)
    positions = np.array([[20.0, 20.0], [45.0, 20.0], [20.0, 45.0], [45.0, 45.0]])
    planner = PackPlanner(replace(CONFIG, dash=dash), SPEC)
    plan = planner.plan(belief, positions)
    assert plan.mode == "frontier"
    assert plan.frontier_goal is not None and plan.frontier_goal[0] > 250
    assert plan.leader_path is not None and np.allclose(plan.leader_path[-1], plan.frontier_goal)
    leader = plan.start_robot
    hop = path_length(plan.paths[leader])
    if dash:  # over the known ground, one convoy move longer than a hop (planner/dash.py)
        assert planner.motion == "dash" and hop > planner.step_radius
    else:  # the paper's chain: one hop
        assert hop == pytest.approx(min(planner.step_radius, path_length(plan.leader_path)))
    for _ in range(40):  # follow the plans (teleporting): every one connected
        check_plan(plan, positions, belief)
        positions = plan.targets
        if np.linalg.norm(positions[leader] - plan.frontier_goal) < 1.0:
            break
        plan = planner.plan(belief, positions)
        assert plan.mode == "frontier"
    else:
        pytest.fail("the leader never reached the frontier goal")


def test_frontier_mode_when_coverage_stalls() -> None:
    belief = BeliefMap.empty(200, 200)
    positions = np.array([[100.0, 100.0], [120.0, 100.0]])
    planner = PackPlanner(CONFIG, SPEC)
    modes = []
    for _ in range(CONFIG.stall_iterations + 1):  # the robots follow every plan; the map never grows
        plan = planner.plan(belief, positions)
        modes.append(plan.mode)
        positions = plan.targets
    assert modes[:-1] == ["dfs"] * CONFIG.stall_iterations  # V is high everywhere...
    assert modes[-1] in ("frontier", "done")  # ...but nothing new was learnt for K iterations


def test_a_refused_move_is_not_proposed_again() -> None:
    """The robots did not move (the trajectory stage refused the plan) and the map did not
    grow: with ``refuse_futile`` the next plan is another one, here Algorithm 3 at once instead
    of after K iterations."""
    belief = BeliefMap.empty(200, 200)
    positions = np.array([[100.0, 100.0], [120.0, 100.0]])
    planner = PackPlanner(replace(CONFIG, refuse_futile=True), SPEC)
    first = planner.plan(belief, positions)
    second = planner.plan(belief, positions)
    assert first.mode == "dfs" and not np.allclose(first.targets, positions)
    assert not np.allclose(second.targets, first.targets, atol=1.0)
    assert second.mode in ("frontier", "done")


def boxed_in_belief(outside_patch: bool) -> BeliefMap:
    occupied = boxes_world(200, 200, [(60, 60, 140, 63), (60, 137, 140, 140), (60, 60, 63, 140), (137, 60, 140, 140)])
    known = np.zeros(occupied.shape, dtype=bool)
    known[60:140, 60:140] = True
    if outside_patch:
        known[10:30, 10:30] = True  # known free land outside the box, touching the unknown
    return known_belief(occupied, known)


@pytest.mark.parametrize("outside_patch", [False, True])
def test_boxed_in_pack_terminates_without_spinning(outside_patch) -> None:
    belief = boxed_in_belief(outside_patch)
    positions = np.array([[90.0, 90.0], [110.0, 90.0], [100.0, 110.0]])
    planner = PackPlanner(CONFIG, SPEC)
    for calls in range(1, 4):  # noqa: B007 (the count is checked after the loop)
        plan = planner.plan(belief, positions)
        positions = plan.targets
        if plan.termination is not None:
            break
    assert plan.mode == "done" and plan.termination == NO_REACHABLE_FRONTIER
    assert calls <= 2
    assert all(len(path) == 1 for path in plan.paths)


def test_unreachable_frontier_gets_blacklisted_and_the_run_ends() -> None:
    # The belief never changes (no sensing): every goal the pack reaches stays a
    # frontier, so each must fail, be blacklisted, be tried once more, and the planner
    # must end, saying the frontier is reachable but failed (not "no reachable frontier").
    occupied = np.zeros((120, 120), dtype=bool)
    known = np.zeros(occupied.shape, dtype=bool)
    known[:, :60] = True
    belief = known_belief(occupied, known)
    positions = np.array([[20.0, 60.0], [45.0, 60.0]])
    planner = PackPlanner(PlannerConfig(blacklist_after=2, stall_iterations=2), SPEC)
    for _ in range(300):
        plan = planner.plan(belief, positions)
        check_plan(plan, positions, belief)
        positions = plan.targets
        if plan.termination is not None:
            break
    assert plan.termination == FRONTIER_FAILED
    assert planner.blacklist.banned


def test_robot_without_candidates_stays_connected() -> None:
    # A corridor 10 wide: the circle around the parent crosses it at two short arcs
    # only, where the 12 candidates miss; the child must still stay in range.
    occupied = np.ones((100, 300), dtype=bool)
    occupied[45:55, :] = False
    belief = known_belief(occupied)
    belief.cells[45:55, 250:] = 0  # unknown far end
    positions = np.array([[60.0, 50.0], [80.0, 50.0], [100.0, 50.0]])
    planner = PackPlanner(CONFIG, SPEC)
    for _ in range(10):
        plan = planner.plan(belief, positions)
        check_plan(plan, positions, belief)
        positions = plan.targets
    assert positions[:, 0].max() > 120.0  # the pack made its way down the corridor


def test_registry() -> None:
    assert "pack" in known_planners()
    planner: Planner = make_planner("pack", CONFIG, SPEC, np.random.default_rng(0))
    assert planner.name == "pack"
    with pytest.raises(ValueError, match="pack"):
        make_planner("nope", CONFIG, SPEC, np.random.default_rng(0))


@pytest.mark.parametrize(
    ("field", "value"),
    [("angles", 2), ("margin", 1.0), ("clearance", -1.0), ("step_radius", 0.0), ("stall_iterations", 0),
     ("union_gain", 1), ("travel_price", "time"), ("hop_gain", "leader"), ("keep_formation", "yes"),
     ("rate_switch", 0), ("tether_guard", 1), ("exact_spacing", 1), ("skip_creeps", 1), ("spare_journeys", 1),
     ("dash", 1), ("scrap_gain", -0.1), ("scrap_gain", float("nan")), ("hop_scale", 0.0),
     ("hop_scale", float("inf")), ("dash_to", "far"), ("scrap_goals", 1),
     ("verify_unreachable", 1), ("swath_gain", "all"), ("squeeze", 1), ("sweep", 1)],
)
def test_config_rejects_bad_values(field, value) -> None:
    with pytest.raises(ValueError, match=f"^{field}="):
        PlannerConfig(**{field: value})


def test_occupied_cells_are_obstacles_in_a_plan() -> None:
    belief = BeliefMap.empty(200, 200)
    belief.cells[:, 120:124] = OCCUPIED
    positions = np.array([[100.0, 100.0]])
    plan = PackPlanner(CONFIG, SPEC).plan(belief, positions)
    assert plan.targets[0][0] <= 120 - INFLATION or plan.targets[0][0] >= 124 + INFLATION


def test_the_papers_method_is_available_by_name() -> None:
    paper = make_planner("pack-paper", CONFIG, SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner) and paper.name == "pack-paper"
    assert paper.config.follow == "dfs" and paper.config.start_robot == "max-gain"
    assert paper.config.resume_gain == paper.config.gain_threshold
    assert make_planner("pack", CONFIG, SPEC, np.random.default_rng(0)).config.follow == "convoy"
    # the paper's scoring of Algorithms 1-2, whatever the pack's defaults and the scenario say
    paper = make_planner("pack-paper", SPREAD, SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner)
    assert not paper.config.union_gain and not paper.config.keep_formation
    assert paper.config.travel_price == "path" and paper.config.hop_gain == "robot" and not paper.config.rate_switch
    paper = make_planner("pack-paper", HOP, SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner) and paper.config.hop_scale == 1.0
    paper = make_planner("pack-paper", replace(CONFIG, swath_gain="paths"), SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner) and paper.config.swath_gain == "off"
    paper = make_planner("pack-paper", replace(CONFIG, sweep=True), SPEC, np.random.default_rng(0))
    assert isinstance(paper, PackPlanner) and not paper.config.sweep


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_the_start_robot_hops_hop_scale_step_radii_in_the_open(scale: float) -> None:
    # all unknown, no obstacles: the start robot's best candidate is on its circle of hop_scale * R_c,
    # and its children follow within the link range of its new position
    belief = BeliefMap.empty(400, 400)
    positions = np.array([[200.0, 200.0], [225.0, 200.0], [200.0, 225.0]])
    planner = PackPlanner(replace(CONFIG, hop_scale=scale, hop_rings=False), SPEC)
    plan = planner.plan(belief, positions)
    check_plan(plan, positions, belief)
    start = plan.start_robot
    assert plan.mode == "dfs" and start is not None
    hop = float(np.linalg.norm(plan.targets[start] - positions[start]))
    assert hop == pytest.approx(scale * SPEC.comm_range)


@pytest.mark.parametrize("start_robot", ["max-gain", "max-degree"])
def test_the_start_robot_strategy(start_robot: str) -> None:
    # robot 2 sees the most unknown (the east half), robot 1 has the most neighbours
    occupied = np.zeros((120, 120), dtype=bool)
    known = np.zeros(occupied.shape, dtype=bool)
    known[:, :70] = True
    belief = known_belief(occupied, known)
    positions = np.array([[20.0, 60.0], [40.0, 60.0], [68.0, 60.0], [40.0, 80.0], [40.0, 40.0]])
    planner = PackPlanner(PlannerConfig(start_robot=start_robot), SPEC)
    plan = planner.plan(belief, positions)
    assert plan.start_robot == (2 if start_robot == "max-gain" else 1)


@pytest.mark.parametrize("open_ahead", [True, False])
@pytest.mark.parametrize("swath_gain", ["paths", "hop", "off"])
def test_the_hop_rings_take_the_long_hop_only_into_open_unseen_ground(open_ahead: bool, swath_gain: str) -> None:
    # ``hop_rings``: the start robot is offered R_c and 2 R_c; the far ring wins only where it sees
    # more of the unknown, so beyond a band of unknown round the pack (explored ground) it hops R_c.
    # Scored by the stops the band may reach 60 (the near ring's discs see it all); by the swath
    # (``swath_gain``) the far hop's scans see what lies beyond the near ring's swath (55 out), so
    # the band ends at 40 for the tie that sends the pack the shorter hop
    belief = BeliefMap.empty(400, 400)
    positions = np.array([[200.0, 200.0], [225.0, 200.0], [200.0, 225.0]])
    ys, xs = np.mgrid[0:400, 0:400]
    for x, y in positions:  # what the pack has scanned where it stands
        belief.cells[np.hypot(xs + 0.5 - x, ys + 0.5 - y) <= SPEC.sensing_range] = FREE
    if not open_ahead:
        belief.cells[np.hypot(xs + 0.5 - 205.0, ys + 0.5 - 205.0) > (40.0 if swath_gain != "off" else 60.0)] = FREE
    plan = PackPlanner(replace(CONFIG, swath_gain=swath_gain), SPEC).plan(belief, positions)
    check_plan(plan, positions, belief)
    start = plan.start_robot
    assert plan.mode == "dfs" and start is not None
    hop = float(np.linalg.norm(plan.targets[start] - positions[start]))
    expected = CONFIG.hop_scale * SPEC.comm_range if open_ahead else SPEC.comm_range
    assert CONFIG.hop_rings and hop == pytest.approx(expected)
