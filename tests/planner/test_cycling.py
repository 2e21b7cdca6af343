"""The fallback's cycle rule (``planner/cycles.py``): a pack back, twice, on a flat map, where a recorded
move started starts the fallback before K flat iterations, once per growth of the map."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.config import PlannerConfig
from planner.placement import Placement
from planner.rewind import Rewind, _Move
from planner.spec import PackSpec
from tests.planner.test_liveness import COMM, RADIUS, SENSING

HERE = np.array([[10.0, 10.0], [20.0, 10.0]])
THERE = np.array([[30.0, 10.0], [20.0, 10.0]])


CONFIG = PlannerConfig()
CYCLES = CONFIG.stall_iterations // 2 + 1  # 3: three loops of two moves outlast the loop's K of 5


def _rewind() -> Rewind:
    spec = PackSpec(COMM, SENSING, RADIUS)
    return Rewind(CONFIG, spec, Placement(CONFIG, spec))


def _move(start: np.ndarray, end: np.ndarray, known: int) -> _Move:
    return _Move(start.copy(), [np.array([a, b]) for a, b in zip(start, end, strict=True)], np.array([[0, 1]]), known)


def _cycle(rewind: Rewind, known: int, moves: int = 2) -> bool:
    """A hop from HERE and the retreat back (``moves`` recorded), the pack back HERE; does the rule fire?"""
    rewind._moves.append(_move(HERE, THERE, known))
    if moves == 2:
        rewind._moves.append(_move(THERE, HERE, known))
    rewind._erase_loops(HERE, known)
    assert not rewind._moves  # the loop is erased either way
    return rewind.cycles.cycling(known)


def test_a_hop_and_its_retreat_twice_on_a_flat_map_start_the_fallback_once() -> None:
    rewind = _rewind()
    assert [_cycle(rewind, 1000) for _ in range(CYCLES)] == [False] * (CYCLES - 1) + [True]
    assert not any(_cycle(rewind, 1000) for _ in range(3 * CYCLES))  # once per map: the window rules again
    grown = 1000 + int(np.ceil(rewind.growth))
    assert [_cycle(rewind, grown) for _ in range(CYCLES)] == [False] * (CYCLES - 1) + [True]


def test_a_move_held_at_its_start_or_a_loop_that_saw_enough_is_no_cycle() -> None:
    rewind = _rewind()
    assert not any(_cycle(rewind, 1000, moves=1) for _ in range(3 * CYCLES))  # a hold: left to the window
    rewind = _rewind()
    step = int(np.ceil(rewind.growth))
    for k in range(3 * CYCLES):  # the map grows by ``growth`` in every loop: progress, not a cycle
        rewind._moves += [_move(HERE, THERE, 1000 + k * step), _move(THERE, HERE, 1000 + k * step)]
        rewind._erase_loops(HERE, 1000 + (k + 1) * step)
        assert not rewind.cycles.cycling(1000 + (k + 1) * step)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 20), st.sampled_from([1, 2])), min_size=1, max_size=30))
def test_the_rule_fires_only_after_cycles_flat_returns_and_once_per_growth(events: list[tuple[int, int]]) -> None:
    """Each event: the map grows by some cells, then one loop of 1 or 2 moves ends where it began."""
    rewind = _rewind()
    known, fired_at, flat_returns = 1000, None, []
    for grow, moves in events:
        start = known
        known += grow
        fired = _grown_cycle(rewind, start, known, moves)
        if moves == 2 and known - start < rewind.growth:
            flat_returns.append(known)
        flat_returns = [at for at in flat_returns if known - at < rewind.growth]
        if fired:
            assert len(flat_returns) >= CYCLES
            assert fired_at is None or known - fired_at >= rewind.growth
            fired_at, flat_returns = known, []


def _grown_cycle(rewind: Rewind, start: int, known: int, moves: int) -> bool:
    rewind._moves.append(_move(HERE, THERE, start))
    if moves == 2:
        rewind._moves.append(_move(THERE, HERE, start))
    rewind._erase_loops(HERE, known)
    return rewind.cycles.cycling(known)
