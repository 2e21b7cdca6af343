"""The planner contract (planner/interface.py), checked on every registered planner.

A planner added to the registry is tested here without a line of new test code; the
one that breaks a promise of ``PackPlan`` is then not the one nobody tested.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

import planner.baselines  # noqa: F401  (registers the baselines)
from core.nodes import ExternalNode, Fixed, Waypoints
from planner.belief import OCCUPIED, BeliefMap
from planner.config import PlannerConfig
from planner.graph import edge_lengths
from planner.interface import MODES, PackPlan, known_planners, make_planner
from planner.spec import PackSpec, Ranges
from tests.planner.test_pack import pack_positions
from tests.planner.test_paths import distance_to_cells
from tests.planner.worlds import grid_scan, known_belief, random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
CONFIG = PlannerConfig()
SPACING = 2 * SPEC.robot_radius + CONFIG.clearance
"""The least distance between two robots' targets: 2 * radius + clearance [map units]."""

UNCONSTRAINED = {"frontier"}
"""Planners that keep no link by design (the cost-of-the-constraint baseline): no tree."""

OWN_NODES = {"fixed-base": lambda planner: planner.base.position[None]}
"""External nodes a planner adds itself, before the ones it is given: fixed-base keeps its
base station (node 0 of its ``external_edges``) in the tree."""

TOLERANCE = 1e-6


def _samples(path: np.ndarray, step: float = 0.5) -> np.ndarray:
    """Points along a polyline at most ``step`` apart, its vertices included."""
    pieces = [path[:1]]
    for start, end in zip(path[:-1], path[1:], strict=True):
        count = max(1, int(np.ceil(np.linalg.norm(end - start) / step)))
        pieces.append(start + np.linspace(0.0, 1.0, count + 1)[1:, None] * (end - start))
    return np.concatenate(pieces)


def check_contract(
    name: str, plan: PackPlan, positions: np.ndarray, belief: BeliefMap, others: np.ndarray,
    others_now: np.ndarray | None = None,
) -> None:  # fmt: skip
    """What every planner promises about one plan from ``positions`` on ``belief``.

    ``others``: ``(K, 2)`` the network's nodes outside the pack (a base station) where they
    are when the robots reach their targets; ``others_now``: where they are now, if they
    move (a base on its schedule) [map units].
    """
    count = len(positions)
    assert plan.mode in MODES
    assert plan.start_robot is None or 0 <= plan.start_robot < count
    # ---- targets: in the map, and spaced (robots already closer may not close in) ----
    assert plan.targets.shape == (count, 2) and np.all(np.isfinite(plan.targets))
    assert np.all(plan.targets >= 0) and np.all(plan.targets <= [belief.width, belief.height])
    now = np.linalg.norm(positions[:, None] - positions[None], axis=2)
    new = np.linalg.norm(plan.targets[:, None] - plan.targets[None], axis=2)
    apart = ~np.eye(count, dtype=bool)
    assert np.all(new[apart] >= np.minimum(SPACING, now[apart]) - TOLERANCE)
    # ---- paths: from each robot to its target, clear of the known obstacles ----
    assert len(plan.paths) == count
    occupied = belief.cells == OCCUPIED
    for path, start, target in zip(plan.paths, positions, plan.targets, strict=True):
        assert path.ndim == 2 and path.shape[1] == 2
        np.testing.assert_allclose(path[0], start)
        np.testing.assert_allclose(path[-1], target)
        if len(path) > 1 and occupied.any():
            # A robot that a new scan finds too close to an obstacle may only move away.
            clearance = distance_to_cells(_samples(path), occupied)
            assert clearance.min() >= min(SPEC.robot_radius, clearance[0]) - TOLERANCE
    # ---- the connection tree: spans the pack and the nodes, every link within the link range ----
    edges, external = plan.tree_edges, plan.external_edges
    size = count + len(others)
    assert external.ndim == 2 and external.shape[1] == 2
    if name in UNCONSTRAINED:
        assert edges.shape == (0, 2) and external.shape == (0, 2)
    else:
        assert np.all((edges >= 0) & (edges < count))
        # every link to a node touches a node; both lists together are one spanning tree
        assert np.all((external >= 0) & (external < size)) and np.all(np.any(external >= count, axis=1))
        network = np.vstack([edges, external])
        assert len(network) == size - 1
        graph = csr_matrix((np.ones(len(network)), (network[:, 0], network[:, 1])), shape=(size, size))
        assert connected_components(graph, directed=False)[0] == 1
        assert 0 < plan.link_range <= SPEC.comm_range
        # a node stands where it is given: its links are measured from there, now and at the targets
        now = others if others_now is None else others_now
        at_targets, at_start = np.vstack([plan.targets, others]), np.vstack([positions, now])
        assert np.all(edge_lengths(at_targets, network) <= plan.link_range + TOLERANCE)
        assert np.all(edge_lengths(at_start, network) <= SPEC.comm_range + TOLERANCE)
    # ---- the debug fields: one entry per candidate, or not reported ----
    m = len(plan.candidates)
    assert plan.candidates.shape == (m, 2)
    for field in ("candidate_visibility", "candidate_metric", "candidate_robot", "candidate_admissible"):
        assert getattr(plan, field).shape in {(0,), (m,)}, field
    if len(plan.candidate_robot):
        # A candidate evaluated for a robot says whether it could have been chosen.
        assert plan.candidate_admissible.shape == (m,) and plan.candidate_admissible.dtype == bool
        assert np.all((plan.candidate_robot >= 0) & (plan.candidate_robot < count))


def test_every_registered_planner_is_checked() -> None:
    assert {"pack", "population", "frontier", "fixed-base"} <= set(known_planners())
    assert UNCONSTRAINED <= set(known_planners())


@pytest.mark.parametrize("name", known_planners())
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(1, 6), known_share=st.floats(0.0, 1.0))
def test_every_plan_keeps_the_contract(name: str, seed: int, count: int, known_share: float) -> None:
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    positions = pack_positions(rng, occupied, count, Ranges.of(CONFIG, SPEC).link_range)
    assume(positions is not None)
    belief = known_belief(occupied, rng.random(occupied.shape) < known_share)
    planner = make_planner(name, CONFIG, SPEC, np.random.default_rng(seed))
    for _ in range(3):  # a few rounds: planners keep state between calls
        belief.apply_scan(grid_scan(occupied, positions, SPEC.sensing_range))
        before, cells = positions.copy(), belief.cells.copy()
        plan = planner.plan(belief, positions)
        np.testing.assert_array_equal(positions, before)  # a planner never changes its inputs
        np.testing.assert_array_equal(belief.cells, cells)
        others = OWN_NODES[name](planner) if name in OWN_NODES else np.empty((0, 2))
        check_contract(name, plan, positions, belief, others)
        positions = plan.targets.copy()


@pytest.mark.parametrize("name", known_planners())
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(1, 5), known_share=st.floats(0.0, 1.0))
def test_every_plan_keeps_a_fixed_external_node_in_its_tree(name: str, seed: int, count: int, known_share: float):
    """A base station handed to ``plan`` is a vertex of every tree, linked within the link
    range at the targets with the node where it stands (the pack planner also asserts on
    every plan that its round left the node where it was)."""
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    vertices = pack_positions(rng, occupied, count + 1, Ranges.of(CONFIG, SPEC).link_range)
    assume(vertices is not None)
    positions, station = vertices[:-1], vertices[-1]  # the node: one more member of a connected pack
    base = ExternalNode("base", Fixed((float(station[0]), float(station[1]))))
    belief = known_belief(occupied, rng.random(occupied.shape) < known_share)
    planner = make_planner(name, CONFIG, SPEC, np.random.default_rng(seed))
    for _ in range(3):
        belief.apply_scan(grid_scan(occupied, positions, SPEC.sensing_range))
        plan = planner.plan(belief, positions, (base,))
        own = OWN_NODES[name](planner) if name in OWN_NODES else np.empty((0, 2))
        check_contract(name, plan, positions, belief, np.vstack([own, station]))
        positions = plan.targets.copy()


FOLLOWS_SCHEDULES = {"pack", "pack-paper", "fixed-base"}
"""Planners that keep a link to a moving node (issue #16); the others refuse one by name."""


@pytest.mark.parametrize("name", sorted(set(known_planners()) - UNCONSTRAINED - FOLLOWS_SCHEDULES))
def test_a_moving_node_is_refused_by_name_by_planners_that_keep_fixed_nodes_only(name: str) -> None:
    truck = ExternalNode("truck", Waypoints([(10.0, 10.0), (90.0, 10.0)], speed=2.0))
    planner = make_planner(name, CONFIG, SPEC, np.random.default_rng(0))
    with pytest.raises(ValueError, match="'truck' moves"):
        planner.plan(BeliefMap.empty(100, 100), np.array([[20.0, 20.0]]), (truck,))


@pytest.mark.parametrize("name", sorted(FOLLOWS_SCHEDULES - set(OWN_NODES)))  # fixed-base in a run: the pack's
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(1, 5), speed=st.floats(0.5, 5.0), horizon=st.floats(0.5, 4.0))
def test_every_plan_keeps_a_moving_node_in_its_tree_where_it_will_be(
    name: str, seed: int, count: int, speed: float, horizon: float
) -> None:
    """A base on a schedule (issue #16): every plan's tree spans the pack and the base with
    each link to it within the link range of where the base will be at the horizon, and
    the pack keeps the contract toward that point (it is the round's node target). The base
    drives at most 20 map units a round, which one move of a robot always covers; a base
    that outruns the pack is the run loop's to end ("the pack cannot keep up with the base")."""
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    vertices = pack_positions(rng, occupied, count + 1, Ranges.of(CONFIG, SPEC).link_range)
    assume(vertices is not None)
    positions, station = vertices[:-1], vertices[-1]
    heading = rng.uniform(0, 2 * np.pi)
    far = station + 200.0 * np.array([np.cos(heading), np.sin(heading)])
    road = Waypoints([tuple(station), tuple(far)], speed=speed)
    belief = known_belief(occupied, rng.random(occupied.shape) < 0.5)
    planner = make_planner(name, CONFIG, SPEC, np.random.default_rng(seed))
    time = 0.0
    for _ in range(3):
        belief.apply_scan(grid_scan(occupied, positions, SPEC.sensing_range))
        base = ExternalNode("base", road, time=time, horizon=horizon)
        plan = planner.plan(belief, positions, (base,))
        own = OWN_NODES[name](planner) if name in OWN_NODES else np.empty((0, 2))
        check_contract(name, plan, positions, belief, np.vstack([own, base.planned_position]),
                       np.vstack([own, base.position]))  # fmt: skip
        positions, time = plan.targets.copy(), time + horizon
