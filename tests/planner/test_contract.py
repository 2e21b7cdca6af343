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
from planner.belief import OCCUPIED, BeliefMap
from planner.config import PackSpec, PlannerConfig, Ranges
from planner.interface import MODES, PackPlan, known_planners, make_planner
from tests.planner.test_pack import pack_positions
from tests.planner.test_paths import distance_to_cells
from tests.planner.worlds import grid_scan, known_belief, random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
CONFIG = PlannerConfig()
SPACING = 2 * SPEC.robot_radius + CONFIG.clearance
"""The least distance between two robots' targets: 2 * radius + clearance [map units]."""

UNCONSTRAINED = {"frontier"}
"""Planners that keep no link by design (the cost-of-the-constraint baseline): no tree."""

OTHER_NODES = {"fixed-base": lambda planner: planner.base[None]}
"""The network's nodes outside the pack that a planner's tree leans on: fixed-base plans
for the pack plus its base station and hands back the pack's links only, so its tree
edges span the pack only together with the links to the base."""

TOLERANCE = 1e-6


def _samples(path: np.ndarray, step: float = 0.5) -> np.ndarray:
    """Points along a polyline at most ``step`` apart, its vertices included."""
    pieces = [path[:1]]
    for start, end in zip(path[:-1], path[1:], strict=True):
        count = max(1, int(np.ceil(np.linalg.norm(end - start) / step)))
        pieces.append(start + np.linspace(0.0, 1.0, count + 1)[1:, None] * (end - start))
    return np.concatenate(pieces)


def check_contract(
    name: str, plan: PackPlan, positions: np.ndarray, belief: BeliefMap, others: np.ndarray
) -> None:
    """What every planner promises about one plan from ``positions`` on ``belief``.

    ``others``: ``(K, 2)`` the network's nodes outside the pack (a base station) [map units].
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
    # ---- the connection tree: spans the pack, every link within the link range ----
    edges = plan.tree_edges
    if name in UNCONSTRAINED:
        assert edges.shape == (0, 2)
    else:
        assert len(edges) <= count - 1 and np.all((edges >= 0) & (edges < count))
        assert 0 < plan.link_range <= SPEC.comm_range
        assert np.all(new[edges[:, 0], edges[:, 1]] <= plan.link_range + TOLERANCE)
        # The tree's edges, with the links to the other nodes, connect the whole network.
        to_others = np.linalg.norm(plan.targets[:, None] - others[None], axis=2) <= plan.link_range + TOLERANCE
        robots, nodes = np.nonzero(to_others)
        tails = np.concatenate([edges[:, 0], robots])
        heads = np.concatenate([edges[:, 1], count + nodes])
        size = count + len(others)
        graph = csr_matrix((np.ones(len(tails)), (tails, heads)), shape=(size, size))
        assert connected_components(graph, directed=False)[0] == 1
        if not len(others):
            assert len(edges) == count - 1
        assert np.all(now[edges[:, 0], edges[:, 1]] <= SPEC.comm_range + TOLERANCE)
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
        others = OTHER_NODES[name](planner) if name in OTHER_NODES else np.empty((0, 2))
        check_contract(name, plan, positions, belief, others)
        positions = plan.targets.copy()
