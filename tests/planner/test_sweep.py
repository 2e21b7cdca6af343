"""The line-abreast sweep (planner/sweep.py): every admitted line keeps the pack's links and spacing.

Random worlds of boxes, known round a random connected pack: every candidate the sweep admits must
keep each tree link within the transit range and every pair min(spacing, its gap now) apart at
every sampled instant of the straight synchronous move, its targets within the link range, and its
segments clear of the inflated known obstacles.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from core.nodes import ExternalNode, Fixed
from planner.belief import FREE, OCCUPIED, BeliefMap
from planner.config import PlannerConfig
from planner.pack import PackPlanner
from planner.spec import PackSpec
from planner.sweep import admitted, both_ends_tree
from planner.walkback import guard_clear
from tests.planner.worlds import random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
SAMPLES = np.linspace(0.0, 1.0, 201)


def _known_round(occupied: np.ndarray, positions: np.ndarray, radius: float) -> BeliefMap:
    """A belief that knows the cells within ``radius`` of a robot, exactly; the rest unknown."""
    belief = BeliefMap.empty(occupied.shape[1], occupied.shape[0])
    rows, cols = np.mgrid[0 : occupied.shape[0], 0 : occupied.shape[1]]
    centres = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    known = (np.linalg.norm(centres[:, :, None] - positions[None, None], axis=-1) <= radius).any(axis=-1)
    belief.cells[known] = np.where(occupied[known], OCCUPIED, FREE)
    return belief


def _world(seed: int):
    """A 240 x 240 map of random boxes and a random connected pack of 2-7 robots in free cells."""
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 240, 240, int(rng.integers(0, 8)), size=30)
    planner = PackPlanner(PlannerConfig(sweep=True), SPEC)
    link, spacing = planner.link_range, planner.min_separation
    positions = [rng.uniform(80, 160, size=2)]
    for _ in range(int(rng.integers(1, 7))):
        for _attempt in range(50):
            point = positions[int(rng.integers(len(positions)))] + rng.uniform(-link, link, size=2)
            gaps = np.linalg.norm(np.array(positions) - point, axis=1)
            if gaps.min() >= spacing and gaps.min() <= link:
                positions.append(point)
                break
    pack = np.array(positions)
    free = ~occupied[np.floor(pack[:, 1]).astype(int), np.floor(pack[:, 0]).astype(int)]
    belief = _known_round(occupied, pack, float(rng.uniform(15, 40)))
    return planner, belief, pack if free.all() else pack[:0]


def _admitted(seed: int):
    planner, belief, positions = _world(seed)
    if len(positions) < 2:
        return planner, belief, positions, None, None, np.empty(0, dtype=np.intp)
    round_ = planner._round(belief, positions, np.empty((0, 2)), False)
    targets, linked, chosen = admitted(planner.placement, round_)
    return planner, belief, positions, targets, linked, chosen


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_every_admitted_sweep_keeps_the_links_and_the_spacing_and_is_clear(seed):
    planner, belief, positions, targets, linked, chosen = _admitted(seed)
    if not len(chosen):
        return
    roadmap = planner.roadmap(belief)
    transit, link, spacing = planner.transit_range, planner.link_range, planner.min_separation
    count = len(positions)
    first, second = np.triu_indices(count, k=1)
    start_gap = np.linalg.norm(positions[first] - positions[second], axis=1)
    rows, cols = np.nonzero(belief.cells == OCCUPIED)
    occupied_centres = cKDTree(np.column_stack([cols + 0.5, rows + 0.5])) if len(rows) else None
    for index in chosen.tolist():
        end = targets[index]
        tree = both_ends_tree(count, linked[index], 0)
        assert tree is not None and len(tree) == count - 1
        # the straight synchronous move, sampled: p(s) = p0 + s (p1 - p0), one s for everyone
        moving = positions[None] + SAMPLES[:, None, None] * (end - positions)[None]
        links = np.linalg.norm(moving[:, tree[:, 0]] - moving[:, tree[:, 1]], axis=2)
        assert links.max() <= transit + 1e-9
        assert np.linalg.norm(end[tree[:, 0]] - end[tree[:, 1]], axis=1).max() <= link + 1e-9
        gaps = np.linalg.norm(moving[:, first] - moving[:, second], axis=2)
        assert np.all(gaps >= np.minimum(spacing, start_gap)[None] - 1e-9)
        assert roadmap.is_clear(end).all()
        assert roadmap.segments_clear(positions, end).all()
        # and independently of the roadmap: no footprint along the move touches a known occupied cell
        if occupied_centres is not None:
            nearest, _ = occupied_centres.query(moving[::4].reshape(-1, 2))
            assert nearest.min() - np.sqrt(0.5) >= SPEC.robot_radius


def test_the_random_worlds_admit_sweeps():
    """The property above is not vacuous: most random packs have admitted sweeps."""
    admitting = sum(len(_admitted(seed)[5]) > 0 for seed in range(30))
    assert admitting >= 20, admitting


def _open_world():
    """An open 300 x 300 map, known within 25 of a compact pack of 5 in its middle."""
    occupied = np.zeros((300, 300), dtype=bool)
    positions = np.array([[150.0, 150.0], [165.0, 150.0], [135.0, 150.0], [150.0, 165.0], [150.0, 135.0]])
    return _known_round(occupied, positions, 25.0), positions


def test_in_the_open_the_sweep_is_chosen_and_its_move_is_a_safe_line():
    belief, positions = _open_world()
    planner = PackPlanner(PlannerConfig(sweep=True), SPEC)
    plan = planner.plan(belief, positions)
    assert planner.motion == "sweep" and plan.mode == "dfs"
    assert all(len(path) == 2 for path in plan.paths)  # straight segments: the straight solve times them
    assert guard_clear(belief, plan.paths, SPEC.robot_radius)
    ends = plan.targets
    assert np.linalg.norm(ends[plan.tree_edges[:, 0]] - ends[plan.tree_edges[:, 1]], axis=1).max() <= planner.link_range
    centred = ends - ends.mean(axis=0)
    assert np.linalg.svd(centred, compute_uv=False)[1] < 1e-6  # a straight line
    default = PackPlanner(PlannerConfig(), SPEC)
    default.plan(belief, positions)
    assert default.motion == "dfs"  # off by default


def test_the_sweep_key_is_validated():
    with pytest.raises(ValueError, match="sweep=1: true or false"):
        PlannerConfig(sweep=1)  # type: ignore[arg-type]


def test_with_an_external_node_the_sweep_stays_off():
    """A pack tied to a base station plans as without the key: the sweep moves no node, so it is not tried."""
    belief, positions = _open_world()
    base = [ExternalNode("base", Fixed((150.0, 125.0)))]
    planner = PackPlanner(PlannerConfig(sweep=True), SPEC)
    plan = planner.plan(belief, positions, base)
    assert planner.motion != "sweep"
    default = PackPlanner(PlannerConfig(), SPEC).plan(belief, positions, base)
    assert np.array_equal(plan.targets, default.targets)
