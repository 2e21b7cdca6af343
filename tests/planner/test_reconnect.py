"""Reconnect first (planner/reconnect.py): the shortest joint motion that rejoins a split network.

The joining (planner/joining.py) translates whole groups; it must rejoin the network and
be no longer than the draw-in it replaces, on random worlds too.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.gain import VisibilityGain
from planner.graph import edge_lengths
from planner.joining import closest_approach, shortest_joining
from planner.pack import PackPlanner
from planner.placement import Placement
from planner.reconnect import motion_cost, network_groups, reconnect_plan, rejoins
from planner.round import Round
from planner.spec import PackSpec, Ranges
from tests.planner.test_paths import distance_to_cells
from tests.planner.worlds import known_belief, random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
CONFIG = PlannerConfig()
RANGES = Ranges.of(CONFIG, SPEC)
LINK = RANGES.link_range


def _round(
    belief: BeliefMap, vertices: np.ndarray, node_count: int = 0, node_targets: np.ndarray | None = None
) -> Round:
    roadmap = PackPlanner(CONFIG, SPEC).roadmap(belief)
    gain = VisibilityGain(belief, SPEC.sensing_range)
    return Round(belief, vertices, roadmap, gain, roadmap.distances_from(vertices), node_count=node_count,
                 node_targets=node_targets)  # fmt: skip


def _draw_in(round_: Round, vertices: np.ndarray) -> tuple[tuple[float, float], bool]:
    """The draw-in's (longest, total) and whether it rejoins, as ``reconnect_plan`` builds it."""
    placement = Placement(CONFIG, SPEC)
    labels = network_groups(vertices, placement.comm_model)
    root = round_.first_node
    if root is None:
        root = int(np.flatnonzero(labels == int(np.argmax(np.bincount(labels))))[0])
    plan = placement.contract(round_, root, "frontier")
    return motion_cost(plan, round_.robot_count), rejoins(plan, placement)


def test_a_broken_chain_meets_half_way() -> None:
    # r2 of a chain 30 apart failed: two pairs 60 apart; each walks half the gap beyond the link range
    vertices = np.array([[40.0, 40.0], [70.0, 40.0], [130.0, 40.0], [160.0, 40.0]])
    round_ = _round(BeliefMap.empty(200, 200), vertices)
    plan = reconnect_plan(Placement(CONFIG, SPEC), round_, vertices)
    assert plan is not None and rejoins(plan, Placement(CONFIG, SPEC))
    longest, total = motion_cost(plan, 4)
    assert abs(longest - (60.0 - LINK) / 2) < 1e-4 and abs(total - 2 * (60.0 - LINK)) < 1e-3
    np.testing.assert_array_equal(plan.tree_edges, [[0, 1], [2, 3]])  # the bridge is not constrained
    np.testing.assert_allclose(edge_lengths(plan.targets, plan.tree_edges), [30.0, 30.0])  # rigid
    draw_in, _ = _draw_in(_round(BeliefMap.empty(200, 200), vertices), vertices)
    assert longest < draw_in[0] and total < draw_in[1]


def test_a_group_with_the_base_stays_and_the_other_walks_the_whole_gap() -> None:
    vertices = np.array([[40.0, 40.0], [100.0, 40.0], [130.0, 40.0], [60.0, 40.0]])  # node 3 linked to robot 0
    round_ = _round(BeliefMap.empty(200, 200), vertices, node_count=1)
    plan = reconnect_plan(Placement(CONFIG, SPEC), round_, vertices)
    assert plan is not None
    np.testing.assert_array_equal(plan.targets[[0, 3]], vertices[[0, 3]])
    assert abs(motion_cost(plan, 3)[0] - (40.0 - LINK)) < 1e-4
    assert rejoins(plan, Placement(CONFIG, SPEC))


def test_three_groups_join_in_one_move_of_the_least_time() -> None:
    # three lone robots on a line 50 apart: the middle one stays, the outer ones walk 50 - L each
    vertices = np.array([[20.0, 50.0], [70.0, 50.0], [120.0, 50.0]])
    labels = network_groups(vertices, SPEC.model())
    roadmap = PackPlanner(CONFIG, SPEC).roadmap(BeliefMap.empty(200, 200))
    targets = shortest_joining(vertices, labels, 3, roadmap, SPEC.model(), LINK, RANGES.min_separation)
    assert targets is not None
    longest = np.linalg.norm(targets - vertices, axis=1).max()
    assert abs(longest - (50.0 - LINK)) < 1e-3  # no joining of three is quicker: two gaps of 50 - L to close


def test_a_block_across_the_straight_line_leaves_the_draw_in() -> None:
    occupied = np.zeros((200, 200), dtype=bool)
    occupied[0:120, 60:140] = True  # a block between the groups, open at the top
    vertices = np.array([[25.0, 40.0], [50.0, 40.0], [150.0, 40.0], [175.0, 40.0]])
    belief = known_belief(occupied)
    round_ = _round(belief, vertices)
    labels = network_groups(vertices, SPEC.model())
    targets = shortest_joining(vertices, labels, 4, round_.roadmap, SPEC.model(), LINK, RANGES.min_separation)
    assert targets is None  # translating through the block is not a motion
    plan = reconnect_plan(Placement(CONFIG, SPEC), round_, vertices)
    assert plan is not None and np.all(round_.roadmap.is_clear(plan.targets))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.integers(0, 10**6), st.integers(2, 6), st.integers(2, 4), st.sampled_from(["none", "fixed", "driving"]))
def test_on_random_worlds_the_chosen_move_is_no_longer_than_the_draw_in_and_rejoins(
    seed: int, count: int, groups: int, node: str
) -> None:
    base = node != "none"
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 200, 200, 5, size=30)
    # groups of robots around random centres, far enough apart to be split
    centres = rng.uniform(25, 175, size=(groups, 2))
    vertices = centres[rng.integers(groups, size=count)] + rng.uniform(-8, 8, size=(count, 2))
    if base:
        vertices = np.vstack([vertices, centres[0] + rng.uniform(-8, 8, size=2)])
    robots = count
    assume(distance_to_cells(vertices, occupied).min() > RANGES.inflation + 0.5)
    assume(closest_approach(vertices, vertices) > RANGES.min_separation + 0.1)
    placement = Placement(CONFIG, SPEC)
    labels = network_groups(vertices, placement.comm_model)
    assume(labels.max() > 0)
    belief = known_belief(occupied)
    planned = vertices[robots:] + rng.uniform(-6, 6, size=(1, 2)) if node == "driving" else None
    plan = reconnect_plan(placement, _round(belief, vertices, int(base), planned), vertices)
    assert plan is not None
    draw_in, draw_in_rejoins = _draw_in(_round(belief, vertices, int(base), planned), vertices)
    chosen = motion_cost(plan, robots)
    if draw_in_rejoins:
        assert rejoins(plan, placement) and chosen <= draw_in
    if planned is not None:
        assert chosen == draw_in  # a base that drives on: the draw-in (planner/reconnect.py)
    roadmap = _round(belief, vertices, int(base)).roadmap
    moved = np.flatnonzero(np.any(plan.targets[:robots] != vertices[:robots], axis=1))
    assert np.all(roadmap.is_clear(plan.targets[moved]))
    # the base is where its schedule puts it, never moved by the plan
    assert np.all(plan.targets[robots:] == (vertices[robots:] if planned is None else planned))
    # the links it keeps are links inside a group
    assert np.all(labels[plan.tree_edges[:, 0]] == labels[plan.tree_edges[:, 1]])
    if planned is not None:
        return
    joined = shortest_joining(vertices, labels, robots, roadmap, placement.comm_model, LINK, RANGES.min_separation)
    if joined is not None:  # a joining rejoins, translates every group rigidly and keeps the spacing
        assert rejoins(plan, placement)
        for g in range(labels.max() + 1):
            shift = joined[labels == g] - vertices[labels == g]
            np.testing.assert_allclose(shift, np.broadcast_to(shift[0], shift.shape), atol=1e-9)
        assert closest_approach(vertices[:robots], joined[:robots]) >= RANGES.min_separation - 1e-9
        assert np.all(roadmap.segments_clear(vertices[moved], joined[moved]))
