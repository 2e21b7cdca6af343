"""The squeeze (planner/squeeze.py): a robot the roadmap cuts off at a door its footprint passes.

A wall with a 7-cell door: the roadmap grows the outline by the simplification tolerance and
inflates it by radius + clearance (4 units a side), so the door is closed on it; the footprint
with the guard's slack and the squeeze's (3 units a side) passes. Robot 0 stands above the door,
linked by radio to robot 1 below it; every known path between them goes round the wall's end.
Traced on soak 23 draw 82 (dense 2805, N 8): the pack wedged so for 240 iterations at 0.33.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

from core.polyline import path_length
from planner.config import PlannerConfig
from planner.convoy import best_chain, gather_move, robot_distances
from planner.merge import path_groups
from planner.motion import closest_approach, longest_gap
from planner.pack import PackPlanner
from planner.spec import PackSpec
from planner.squeeze import squeeze_move
from planner.walkback import guard_clear
from tests.planner.worlds import boxes_world, known_belief

SPEC = PackSpec(comm_range=29.0, sensing_range=14.0, robot_radius=2.0)
DOOR = (50, 57)  # cells 50..56 free


def _world(door_x: float):
    occupied = boxes_world(140, 80, [(0, 38, DOOR[0], 42), (DOOR[1], 38, 110, 42)])
    positions = np.array([[door_x, 50.0], [door_x, 28.0], [door_x + 23.5, 28.0], [door_x - 23.5, 28.0]])
    return known_belief(occupied), positions


def _groups(planner: PackPlanner, belief, positions) -> int:
    distances = planner.roadmap(belief).distances_from(positions)
    return path_groups(robot_distances(positions, distances)[0], planner.transit_range)[0]


def _follow(planner: PackPlanner, belief, positions):
    """Algorithm 3's move toward a goal past the wall's east end, the chain having stalled once."""
    round_ = planner._round(belief, positions, np.empty((0, 2)), False)
    planner.goal.point, planner.goal.leader, planner.goal.stall = np.array([125.0, 20.0]), 2, 1
    return round_, planner.follow.plan(round_)


@pytest.mark.parametrize("door_x", [53.1, 53.5, 53.9])
def test_a_robot_cut_off_at_a_door_its_footprint_passes_squeezes_back(door_x):
    belief, positions = _world(door_x)
    planner = PackPlanner(PlannerConfig(), SPEC)
    transit, spacing = planner.transit_range, planner.min_separation
    assert _groups(planner, belief, positions) == 2  # the door is closed on the roadmap
    distances = planner.roadmap(belief).distances_from(positions)
    assert gather_move(positions, distances, 2, transit, spacing) is None
    assert best_chain(positions, distances, 2, np.array([125.0, 20.0]), transit).left_out == [0]
    round_, plan = _follow(planner, belief, positions)
    assert planner.follow.motion == "squeeze"
    moved = np.linalg.norm(plan.targets - positions, axis=1)
    assert moved[0] > 10 and np.all(moved[1:] == 0)
    assert _groups(planner, belief, plan.targets) == 1  # the split is over: the pack's moves string it again
    # safety: every tree link within the transit range and the spacing kept at every instant, the
    # path clear of the known obstacles by the guard's footprint
    assert len(plan.tree_edges) == len(positions) - 1
    _assert_links_and_spacing(plan.paths, plan.tree_edges, positions, transit, spacing)
    assert guard_clear(belief, plan.paths, SPEC.robot_radius)
    assert path_length(plan.paths[0]) == pytest.approx(22.0 - spacing)


def test_without_the_squeeze_the_cut_off_robot_stays():
    """``squeeze = false`` (and ``pack-paper``) plan as before: nobody walks robot 0 through the door."""
    belief, positions = _world(53.5)
    planner = PackPlanner(PlannerConfig(squeeze=False), SPEC)
    _, plan = _follow(planner, belief, positions)
    assert planner.follow.motion != "squeeze"
    assert np.linalg.norm(plan.targets[0] - positions[0]) < 1e-9


def test_no_squeeze_into_unknown_ground():
    """The segment must cross known free cells only: with the door unknown it is not taken."""
    belief, positions = _world(53.5)
    belief.cells[36:44, 49:58] = 0  # UNKNOWN
    planner = PackPlanner(PlannerConfig(), SPEC)
    _follow(planner, belief, positions)
    assert planner.follow.motion != "squeeze"


def _random_door(seed: int):
    """A wall across a 140 x 80 map with a door 6-9 cells wide at a random place, a few boxes below
    it, robot 0 above the door and the others below: the door may be open or closed on the roadmap,
    robot 0 linked by radio or not."""
    rng = np.random.default_rng(seed)
    door, x0 = int(rng.integers(6, 10)), int(rng.integers(30, 80))
    boxes = [(0, 38, x0, 42), (x0 + door, 38, 140 - int(rng.integers(10, 25)), 42)]
    for _ in range(int(rng.integers(0, 3))):
        bx, by = int(rng.integers(0, 130)), int(rng.integers(2, 20))
        boxes.append((bx, by, bx + int(rng.integers(3, 10)), by + int(rng.integers(3, 8))))
    occupied = boxes_world(140, 80, boxes)
    middle = x0 + door / 2
    positions = [[middle + rng.uniform(-1, 1), 42 + rng.uniform(5, 11)],
                 [middle + rng.uniform(-1.5, 1.5), 38 - rng.uniform(5, 11)]]  # fmt: skip
    for k in range(int(rng.integers(0, 3))):
        side = 1 if k % 2 == 0 else -1
        shift = side * rng.uniform(12, 24) * (1 + k // 2)
        positions.append([positions[1][0] + shift, positions[1][1] + rng.uniform(-3, 3)])
    positions_array = np.array(positions)
    free = ~occupied[np.floor(positions_array[:, 1]).astype(int), np.floor(positions_array[:, 0]).astype(int)]
    return known_belief(occupied), positions_array[free] if free[:2].all() else positions_array[:0]


def _squeezed(seed: int):
    belief, positions = _random_door(seed)
    if len(positions) < 2:
        return None, belief, positions, None
    planner = PackPlanner(PlannerConfig(), SPEC)
    distances = planner.roadmap(belief).distances_from(positions)
    move = squeeze_move(positions, distances, belief, SPEC.robot_radius, planner.transit_range,
                        planner.min_separation, planner.comm_model)  # fmt: skip
    return move, belief, positions, planner


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_squeeze_on_random_walls_keeps_every_link_and_the_spacing_and_ends_a_split(seed):
    """Whenever the squeeze moves: one robot walks, every tree link is within the transit range at
    every instant, no two robots come closer than the spacing (or than they stand), the path is clear
    of the known obstacles by the guard's footprint, and the pack has one path group fewer."""
    move, belief, positions, planner = _squeezed(seed)
    if move is None:
        return
    transit, spacing = planner.transit_range, planner.min_separation
    moved = np.linalg.norm(move.targets - positions, axis=1)
    assert np.count_nonzero(moved) == 1
    walker = int(np.flatnonzero(moved)[0])
    assert len(move.edges) == len(positions) - 1
    assert connected_components(_adjacency(move.edges, len(positions)), directed=False)[0] == 1
    _assert_links_and_spacing(move.paths, move.edges, positions, transit, spacing)
    assert guard_clear(belief, [move.paths[walker]], SPEC.robot_radius)  # the others stand where they stood
    before = _groups(planner, belief, positions)
    assert _groups(planner, belief, move.targets) == before - 1


def test_the_random_walls_do_squeeze():
    """The property above is not vacuous: a good share of the random doors are squeezed through."""
    squeezed = sum(_squeezed(seed)[0] is not None for seed in range(40))
    assert squeezed >= 8, squeezed


def _adjacency(edges, count):
    matrix = np.zeros((count, count), dtype=bool)
    matrix[edges[:, 0], edges[:, 1]] = matrix[edges[:, 1], edges[:, 0]] = True
    return matrix


def _assert_links_and_spacing(paths, edges, positions, transit, spacing):
    """Every tree link within the transit range at every instant; no two robots closer than the
    spacing, or than they stood."""
    for up, down in edges:
        assert longest_gap(paths[up], paths[down]) <= transit + 1e-9
    for i in range(len(positions)):
        for j in range(i + 1, len(positions)):
            start = float(np.linalg.norm(positions[i] - positions[j]))
            assert closest_approach(paths[i], paths[j]) >= min(spacing, start) - 1e-9
