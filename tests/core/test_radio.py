"""The wall-aware comm models (issue 15) against brute-force shapely, on random worlds;
and the belief-side clearance against the ground truth it must never contradict."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.affinity import rotate
from shapely.geometry import LineString, box

from core.comm import (
    COMM_MODELS,
    KnownSightModel,
    LineOfSightModel,
    PathLossModel,
    RadioParams,
    ThicknessPathLossModel,
    make_comm_model,
)
from core.radio import END_SKIP, TOLERANCE, KnownClearance, ObstacleCrossings
from planner.belief import FREE, BeliefMap
from sim.monitor import ConnectivityMonitor
from sim.physics import Physics
from sim.sensing import Lidar
from sim.world import World

SIZE = 80


def random_obstacles(seed: int, count: int) -> list[shapely.Polygon]:
    """``count`` rotated boxes, each at least 2 map units thick (the clearance argument's assumption)."""
    rng = np.random.default_rng(seed)
    shapes = []
    for _ in range(count):
        width, height = rng.uniform(2.0, 20.0, size=2)
        x, y = rng.uniform(5, SIZE - 25, size=2)
        shapes.append(rotate(box(x, y, x + width, y + height), float(rng.uniform(0, 180)), origin="centroid"))
    return shapes


def brute_force_walls(p: np.ndarray, q: np.ndarray, union: shapely.Geometry) -> tuple[int, float]:
    """Pieces of positive length of the segment pq inside ``union``, and their total length."""
    inside = LineString([p, q]).intersection(union)
    parts = [part for part in shapely.get_parts(inside) if part.length > 0]
    return len(parts), float(sum(part.length for part in parts))


def brute_force_linked(name: str, p: np.ndarray, q: np.ndarray, comm_range: float, union, radio: RadioParams) -> bool:
    """The issue's definition of each model, one pair at a time."""
    distance = float(np.linalg.norm(p - q))
    walls, inside = brute_force_walls(p, q, union)
    if name == "disc":
        return distance <= comm_range
    if name == "line-of-sight":
        return distance <= comm_range and walls == 0
    loss = radio.wall_loss_db * walls if name == "path-loss" else radio.thickness_loss_db * inside
    signal = -10 * radio.exponent * math.log10(max(distance, 1e-3) / comm_range) - loss
    return signal >= radio.threshold_db


radios = st.builds(
    RadioParams,
    exponent=st.floats(1.5, 4.0),
    wall_loss_db=st.floats(0.0, 30.0),
    thickness_loss_db=st.floats(0.0, 20.0),
    threshold_db=st.floats(-20.0, 0.0),
)
packs = st.integers(1, 10).flatmap(
    lambda n: st.lists(st.tuples(st.floats(0, SIZE), st.floats(0, SIZE)), min_size=n, max_size=n)
)


@pytest.mark.parametrize("name", sorted(COMM_MODELS))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(0, 8), points=packs, comm_range=st.floats(5, 60), radio=radios)
def test_the_monitor_links_exactly_the_pairs_brute_force_shapely_links(name, seed, count, points, comm_range, radio):
    union = shapely.union_all(random_obstacles(seed, count))
    model = make_comm_model(name, comm_range, union, radio)
    positions = np.array(points, dtype=np.float64)
    rows, cols = np.triu_indices(len(positions), k=1)
    expected = [
        (int(i), int(j)) for i, j in zip(rows, cols, strict=True)
        if brute_force_linked(name, positions[i], positions[j], comm_range, union, radio)
    ]  # fmt: skip
    # the recorded links (world/links), given the monitor's distances as the loop does
    distances = np.linalg.norm(positions[rows] - positions[cols], axis=1)
    assert [tuple(edge) for edge in model.links(positions, distances).tolist()] == expected
    assert [tuple(edge) for edge in model.links(positions).tolist()] == expected
    # the monitor: a violation exactly when the brute-force links leave the pack split
    monitor = ConnectivityMonitor(model)
    margin = monitor.observe(positions, distances)
    parent = list(range(len(positions)))

    def root(k: int) -> int:
        while parent[k] != k:
            k = parent[k]
        return k

    for i, j in expected:
        parent[root(i)] = root(j)
    connected = len({root(k) for k in range(len(positions))}) <= 1
    assert (margin >= 0) == connected
    assert monitor.violations == (0 if connected else 1)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), count=st.integers(1, 8), points=packs)
def test_walls_and_thickness_are_what_shapely_measures(seed, count, points):
    union = shapely.union_all(random_obstacles(seed, count))
    crossings = ObstacleCrossings(union)
    positions = np.array(points, dtype=np.float64)
    first, second = positions, positions[::-1]
    walls, inside = crossings.through(first, second)
    for k in range(len(positions)):
        expected_walls, expected_inside = brute_force_walls(first[k], second[k], union)
        assert walls[k] == expected_walls
        assert inside[k] == pytest.approx(expected_inside, abs=1e-9)


def test_path_loss_is_the_issue_formula_and_generalises_the_disc():
    wall = box(10, -5, 12, 5)
    model = make_comm_model("path-loss", 35.0, wall)
    assert isinstance(model, PathLossModel) and model.margin_unit == "dB" and model.comm_range == 35.0
    p = np.array([[0.0, 0.0], [0.0, 10.0], [0.0, 10.0]])
    q = np.array([[15.0, 0.0], [35.0, 10.0], [35.5, 10.0]])
    margin = model.margins(p, q)
    # SS = P_ref - 10 n log10(d / R_c) - WAF w, threshold P_ref = 0 dB
    assert margin[0] == pytest.approx(-25 * math.log10(15 / 35) - 20)
    assert margin[1] == pytest.approx(0.0, abs=1e-9) and margin[2] < 0  # free space: exactly R_c
    thick = make_comm_model("path-loss-thickness", 35.0, wall)
    assert isinstance(thick, ThicknessPathLossModel)
    assert thick.margins(p[:1], q[:1])[0] == pytest.approx(-25 * math.log10(15 / 35) - 10 * 2.0)
    # a threshold below P_ref lengthens the range to R_c 10^(-threshold / (10 n))
    longer = make_comm_model("path-loss", 35.0, wall, RadioParams(threshold_db=-5.0))
    assert longer.comm_range == pytest.approx(35.0 * 10 ** (5 / 25))
    assert longer.linked(np.array([[0.0, 20.0]]), np.array([[1.0 + 35.0 * 10 ** (5 / 25) - 1.01, 20.0]]))[0]


def test_line_of_sight_blocks_a_wall_but_not_a_touched_corner():
    model = make_comm_model("line-of-sight", 35.0, box(10, 0, 12, 10))
    assert isinstance(model, LineOfSightModel)
    p = np.array([[0.0, 5.0], [0.0, 22.0], [0.0, 20.0], [0.0, 10.0]])
    q = np.array([[20.0, 5.0], [24.0, -2.0], [20.0, 20.0], [24.0, 10.0]])
    # through the wall; through its corner (12, 10) only; clear; along its top face (blocked)
    assert model.linked(p, q).tolist() == [False, True, True, False]
    assert model.margins(p[:1], q[:1])[0] == pytest.approx(-20.0)


def scanned_world(seed: int, count: int, robots: int) -> tuple[World, BeliefMap, np.ndarray]:
    """A random world, seen by the real lidar from random free spots."""
    rng = np.random.default_rng(seed)
    world = World.from_vertices(SIZE, SIZE, [list(s.exterior.coords)[:-1] for s in random_obstacles(seed, count)])
    candidates = rng.uniform(3, SIZE - 3, size=(200, 2))
    free = candidates[world.clearance(candidates) > 2.5][:robots]
    physics = Physics(world, free, 2.0, 10.0, 0.05, 4) if len(free) else None
    belief = BeliefMap.empty(SIZE, SIZE)
    if physics is not None:
        belief.apply_scan(Lidar(physics.space, 20.0, 130).scan(free))
    return world, belief, free


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(1, 8), robots=st.integers(1, 4))
def test_every_obstacle_point_lies_in_or_next_to_a_cell_the_belief_does_not_call_free(seed, count, robots):
    """The assumption of ``core.radio``'s argument, for obstacles >= 2 map units thick."""
    world, belief, _ = scanned_world(seed, count, robots)
    free = belief.cells == FREE
    padded = np.pad(~free, 1, constant_values=True)
    near_unfree = np.zeros_like(free)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near_unfree |= padded[1 + dy : 1 + dy + SIZE, 1 + dx : 1 + dx + SIZE]
    rows, cols = np.nonzero(free & ~near_unfree)
    cells = shapely.box(cols, rows, cols + 1.0, rows + 1.0)
    assert not np.any(shapely.area(shapely.intersection(cells, world.obstacle_union)) > 1e-9)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), count=st.integers(1, 8), robots=st.integers(1, 4), shift=st.integers(0, 10**6))
def test_a_link_the_planner_calls_clear_crosses_no_true_obstacle_moved_by_the_tolerance(seed, count, robots, shift):
    """Between robots (centres at least a radius of 2 from every obstacle), each end moved by up
    to ``TOLERANCE`` (Chebyshev): tracking error and the instants between checked samples."""
    world, belief, spots = scanned_world(seed, count, robots)
    if len(spots) == 0:
        return
    rng = np.random.default_rng(shift)
    model = KnownSightModel.of(35.0, belief.cells == FREE)
    first = spots[rng.integers(0, len(spots), 400)] + rng.uniform(-15, 15, size=(400, 2))
    second = spots[rng.integers(0, len(spots), 400)] + rng.uniform(-15, 15, size=(400, 2))
    robots_fit = (world.clearance(first) >= 2.0) & (world.clearance(second) >= 2.0)
    first, second = first[robots_fit], second[robots_fit]
    linked = model.linked(first, second)
    start = first + rng.uniform(-TOLERANCE, TOLERANCE, size=first.shape)
    end = second + rng.uniform(-TOLERANCE, TOLERANCE, size=second.shape)
    segments = shapely.linestrings(np.stack([start, end], axis=1))
    hit = shapely.length(shapely.intersection(segments, world.obstacle_union)) > 0
    assert not np.any(linked & hit)
    assert END_SKIP + TOLERANCE < 2.0  # the unchecked ends stay inside the robots' bodies


def test_unknown_space_counts_as_wall():
    free = np.zeros((40, 40), dtype=bool)
    free[:, :20] = True  # the east half was never seen
    clearance = KnownClearance(free)
    first, second = np.array([[5.0, 20.0], [5.0, 20.0]]), np.array([[15.0, 20.0], [30.0, 20.0]])
    assert clearance.blocked(first, second).tolist() == [False, True]


@settings(max_examples=60, deadline=None)
@given(points=packs, seed=st.integers(0, 10**6))
def test_the_planners_model_keeps_the_laws_of_every_model(points, seed):
    free = np.random.default_rng(seed).random((SIZE, SIZE)) > 0.02
    model = KnownSightModel.of(30.0, free)
    positions = np.array(points, dtype=np.float64)
    rows, cols = np.triu_indices(len(positions), k=1)
    costs = model.pair_costs(positions)
    assert np.all(costs >= 0) and np.array_equal(costs, model.costs(positions[rows], positions[cols]))
    linked = model.linked(positions[rows], positions[cols])
    assert np.array_equal(linked, model.margins(positions[rows], positions[cols]) >= 0)
    assert np.array_equal(linked, (costs <= 30.0) & ~model.clearance.blocked(positions[rows], positions[cols]))
    assert np.array_equal(model.links(positions), np.column_stack([rows[linked], cols[linked]]).reshape(-1, 2))
