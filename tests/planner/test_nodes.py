"""The pack planner keeps external nodes (a base station) in its tree natively.

A node is a vertex whose target is where it stands: the DFS may root at it and places
its children around it, a stuck walk is walked again from it, the pack draws in toward
it, and it never leads Algorithm 3 (planner/placement.py, planner/goal.py).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from core.nodes import ExternalNode, Fixed
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.gain import VisibilityGain
from planner.graph import edge_lengths
from planner.pack import PackPlanner
from planner.placement import Placement
from planner.round import Round
from planner.spec import PackSpec, Ranges
from tests.planner.test_contract import check_contract
from tests.planner.test_pack import pack_positions
from tests.planner.worlds import grid_scan, known_belief, random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
CONFIG = PlannerConfig()
LINK = Ranges.of(CONFIG, SPEC).link_range


def _round(belief: BeliefMap, vertices: np.ndarray, node_count: int) -> Round:
    roadmap = PackPlanner(CONFIG, SPEC).roadmap(belief)
    gain = VisibilityGain(belief, SPEC.sensing_range)
    return Round(belief, vertices, roadmap, gain, roadmap.distances_from(vertices), node_count=node_count)


def _node(point: np.ndarray, name: str = "base") -> ExternalNode:
    return ExternalNode(name, Fixed((float(point[0]), float(point[1]))))


def test_the_pack_draws_in_toward_its_node_whatever_root_it_is_asked_for() -> None:
    # a stretched chain ending at the node (last): drawing in toward robot 0 would pull the node along
    vertices = np.array([[50.0, 50.0], [75.0, 50.0], [100.0, 50.0], [125.0, 50.0]])
    round_ = _round(BeliefMap.empty(200, 200), vertices, node_count=1)
    plan = Placement(CONFIG, SPEC).contract(round_, 0, "frontier")
    np.testing.assert_array_equal(plan.targets[3], vertices[3])
    assert plan.start_robot == 3
    assert np.any(plan.targets[:3] != vertices[:3])  # the others still draw in
    assert np.all(edge_lengths(plan.targets, plan.tree_edges) <= plan.link_range + 1e-9)


def test_a_dfs_rooted_at_a_node_leaves_it_and_places_its_children_around_it() -> None:
    belief = BeliefMap.empty(200, 200)
    vertices = np.array([[100.0, 100.0], [100.0, 120.0], [100.0, 110.0]])  # robots 0, 1; node 2 between
    round_ = _round(belief, vertices, node_count=1)
    plan, best_visibility = Placement(CONFIG, SPEC).dfs_plan(round_, start=2)
    np.testing.assert_array_equal(plan.targets[2], vertices[2])
    assert plan.start_robot == 2 and best_visibility > 0  # the gain around the node still counts
    children = plan.tree_edges[plan.tree_edges[:, 0] == 2, 1]
    assert len(children) >= 1 and np.any(plan.targets[:2] != vertices[:2])
    np.testing.assert_allclose(np.linalg.norm(plan.targets[children] - vertices[2], axis=1), LINK)


def test_a_node_out_of_its_parents_new_reach_makes_the_walk_restart_from_the_node() -> None:
    # The start robot 0 hops away; the node, its only neighbour's child, must not be left behind.
    belief = BeliefMap.empty(200, 200)
    vertices = np.array([[100.0, 100.0], [100.0 + LINK, 100.0]])
    plan = PackPlanner(CONFIG, SPEC).plan(belief, vertices[:1], (_node(vertices[1]),))
    assert np.linalg.norm(plan.targets[0] - vertices[1]) <= LINK + 1e-9
    assert plan.external_edges.tolist() in ([[0, 1]], [[1, 0]])


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(1, 5), node_count=st.integers(1, 2),
       known_share=st.floats(0.0, 1.0))  # fmt: skip
def test_nodes_stay_in_the_tree_and_never_lead_on_random_worlds(seed, count, node_count, known_share) -> None:
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    vertices = pack_positions(rng, occupied, count + node_count, LINK)
    assume(vertices is not None)
    positions, stations = vertices[:count], vertices[count:]
    nodes = tuple(_node(point, f"node{k}") for k, point in enumerate(stations))
    belief = known_belief(occupied, rng.random(occupied.shape) < known_share)
    # a high gain threshold hands the DFS to Algorithm 3 early: the leader is chosen often
    planner = PackPlanner(PlannerConfig(gain_threshold=0.9, resume_gain=0.9), SPEC)
    for _ in range(4):
        belief.apply_scan(grid_scan(occupied, positions, SPEC.sensing_range))
        plan = planner.plan(belief, positions, nodes)
        check_contract("pack", plan, positions, belief, stations)
        if planner.goal.point is not None:
            assert planner.goal.leader < count
        assert plan.start_robot is None or plan.start_robot < count
        assert np.all(plan.candidate_robot < count)
        positions = plan.targets.copy()


def test_a_taut_chain_from_a_base_that_cannot_follow_its_leader_draws_in_instead_of_holding() -> None:
    # issue #11 (base-centre): the chain base - 0 - 1 - 2 - 3 is taut and the goal lies beyond its
    # reach, so no hop can be followed; the walk from the base then held everyone, every iteration
    base = np.array([20.0, 100.0])
    positions = base + np.array([[LINK * k, 0.0] for k in range(1, 5)])
    occupied = np.zeros((200, 300), dtype=bool)
    known = np.zeros_like(occupied)
    known[:, :170] = True  # the frontier is the column x = 170, 150 from the base: out of 4 links' reach
    belief = known_belief(occupied, known)
    planner = PackPlanner(CONFIG, SPEC)
    planner.goal.point, planner.goal.leader = np.array([171.5, 100.5]), 3
    plan = planner.plan(belief, positions, (_node(base),))
    check_contract("pack", plan, positions, belief, base[None])
    assert plan.mode == "frontier"
    assert np.max(np.linalg.norm(plan.targets - positions, axis=1)) > 1.0  # someone moves: no silent hold
