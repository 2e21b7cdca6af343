"""A walk back over several recorded moves in one checked step (``walkback.joined_back``).

A pack walked back one recorded move per iteration spends as many iterations as it made moves
into a dead end (issue #11, office 1876: 38 moves in 75 iterations). The joined step must end on
a recorded start, and hold every link of its own tree at every instant and the spacing, as any
step of ``walkback.split_back`` must; it stops at the first start that is ``far_enough``.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.config import PlannerConfig
from planner.convoy import retreat_move
from planner.motion import longest_gap, synchronous_samples_of
from planner.paths import build_roadmap
from planner.spec import PackSpec
from planner.walkback import bottleneck_tree, chain_forms, joined_back
from tests.planner.test_liveness import COMM, RADIUS, SENSING
from tests.planner.worlds import known_belief

TRANSIT = COMM * (1 - PlannerConfig().transit_margin)
SPACING = 2 * RADIUS + 1.0
MODEL = PackSpec(COMM, SENSING, RADIUS).model()


def _record(start: np.ndarray, shifts: list[np.ndarray]) -> tuple[list, np.ndarray]:
    """The moves ``(start, paths, edges)`` of a pack shifted by each ``(N, 2)`` shift in turn, oldest
    first, and where it stands after them."""
    moves, here = [], start.copy()
    for shift in shifts:
        there = here + shift
        moves.append((here.copy(), [np.array([a, b]) for a, b in zip(here, there, strict=True)], bottleneck_tree(here)))
        here = there
    return moves, here


def _walk(moves: list, here: np.ndarray, far_enough=lambda positions: False):
    start, paths, edges = moves[-1]
    first = retreat_move(here, start, paths, TRANSIT, MODEL, SPACING, edges, restore_gaps=False)
    assert first is not None
    older = ((s, p, e) for s, p, e in reversed(moves[:-1]))
    return joined_back(first, older, TRANSIT, SPACING, MODEL, far_enough)


def test_a_pack_that_moved_together_walks_every_move_back_in_one_step() -> None:
    line = np.array([[10.0, 10.0], [20.0, 10.0], [30.0, 10.0]])
    shifts = [np.full((3, 2), [6.0, 4.0]), np.full((3, 2), [0.0, 8.0]), np.full((3, 2), [-5.0, 7.0])]
    moves, here = _record(line, shifts)
    move, count = _walk(moves, here)
    assert count == 3 and np.allclose(move.targets, line)


def test_the_joined_step_stops_at_the_first_start_that_is_far_enough() -> None:
    line = np.array([[10.0, 10.0], [20.0, 10.0], [30.0, 10.0]])
    shifts = [np.full((3, 2), [6.0, 4.0]), np.full((3, 2), [0.0, 8.0]), np.full((3, 2), [-5.0, 7.0])]
    moves, here = _record(line, shifts)
    middle = moves[1][0]
    move, count = _walk(moves, here, lambda positions: bool(np.allclose(positions, middle)))
    assert count == 2 and np.allclose(move.targets, middle)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 6))
def test_a_joined_step_ends_on_a_recorded_start_and_keeps_every_link(seed: int, robots: int, count: int) -> None:
    """Moves of random robots (the others stand, as in a DFS move) joined at one rate: the step is
    whatever prefix of them its checks admit, never one that breaks a link or the spacing."""
    rng = np.random.default_rng(seed)
    start = np.column_stack([10.0 + 12.0 * np.arange(robots), np.full(robots, 40.0)])
    shifts = []
    for _ in range(count):
        shift = rng.uniform(-9.0, 9.0, (robots, 2)) * (rng.random(robots) < 0.5)[:, None]
        shifts.append(shift)
    moves, here = _record(start, shifts)
    for _, paths, edges in moves:  # only packs whose recorded moves kept their links
        if any(longest_gap(paths[u], paths[v]) > TRANSIT for u, v in edges):
            return
    start, paths, edges = moves[-1]
    if retreat_move(here, start, paths, TRANSIT, MODEL, SPACING, edges, restore_gaps=False) is None:
        return
    move, walked = _walk(moves, here)
    assert 1 <= walked <= count
    assert np.allclose(move.targets, moves[count - walked][0])  # a configuration the pack stood in
    assert all(np.allclose(path[0], point) for path, point in zip(move.paths, here, strict=True))
    samples = synchronous_samples_of(move.paths)
    for up, down in move.edges:
        now = float(np.linalg.norm(here[up] - here[down]))
        assert longest_gap(move.paths[up], move.paths[down]) <= max(TRANSIT, now) + 1e-6
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=3)
    np.einsum("iis->is", gaps)[:] = np.inf
    assert np.all(gaps.min(axis=2) >= np.minimum(SPACING, gaps[..., 0]) - 1e-6)
    assert len(move.edges) == robots - 1


def test_a_start_walled_off_from_the_goal_is_not_sound() -> None:
    # A start the pack stood in before a wall between it and the goal was seen: no robot has a
    # route there, and the rewind's soundness test said so with an AssertionError (a map_saver
    # office at scale 1 without despeckle, N 6, iteration 201), not False.
    occupied = np.zeros((60, 60), dtype=bool)
    occupied[:, 28:32] = True  # a wall from bottom to top
    roadmap = build_roadmap(known_belief(occupied), RADIUS + 1.0, RADIUS)
    pack = np.array([[10.0, 20.0], [10.0, 30.0]])
    assert not chain_forms(roadmap, pack, (50.0, 25.0), TRANSIT)
    assert chain_forms(roadmap, pack, (15.0, 45.0), TRANSIT)
