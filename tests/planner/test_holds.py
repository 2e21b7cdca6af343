"""The fallback's hold rule (``planner/cycles.HoldRule``): ``stall_iterations + 1`` loop plans in a row
that hold every robot on a flat map start the fallback, before the K = ``rewind_after`` window,
once per growth of the map; a plan that moves, or a map that grows, ends the run of holds.

Dense 405², map seed 7308, N 2 (soak 5 row 44) held both robots for 15 iterations (49 to 63)
before the window started the fallback, whose rewind and convoy then explored the goal in 3."""

from __future__ import annotations

from unittest.mock import patch

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.cycles import HoldRule
from planner.pack import PackPlanner
from planner.spec import PackSpec
from tests.planner.test_liveness import COMM, RADIUS, SENSING, SIZE
from tests.planner.worlds import boxes_world, grid_scan

CONFIG = PlannerConfig()
HOLDS = CONFIG.stall_iterations + 1  # 6: every way out of the loop has had its turn (cycles.py)


def _held_planner() -> tuple[PackPlanner, BeliefMap, np.ndarray]:
    """Two robots in a room with frontier all round; the loop's plan is patched to a hold."""
    occupied = boxes_world(SIZE, SIZE, [(60, 20, 70, 80)])
    positions = np.array([[30.0, 48.0], [38.0, 48.0]])
    belief = BeliefMap.empty(SIZE, SIZE)
    belief.apply_scan(grid_scan(occupied, positions, SENSING))
    return PackPlanner(CONFIG, PackSpec(COMM, SENSING, RADIUS)), belief, positions


def _hold(self, round_, vertices):
    return self.placement.hold(round_, 0, "frontier", None)


def test_the_loop_holding_on_a_flat_map_starts_the_fallback_after_stall_iterations_plus_one_holds():
    """The old code waited for the K = 15 window: the first fallback plan was the 16th call's."""
    planner, belief, positions = _held_planner()
    phases = []
    with patch.object(PackPlanner, "_loop_plan", _hold):
        for _ in range(HOLDS + 1):
            planner.plan(belief, positions)
            phases.append(planner.rewind.phase)
    assert phases == [None] * HOLDS + [phases[-1]] and phases[-1] is not None
    assert planner.motion in ("rewind", "convoy", "gather")


def test_a_moving_plan_or_a_grown_map_ends_the_run_of_holds():
    rule = HoldRule(growth=10.0, stall_iterations=CONFIG.stall_iterations)
    for _ in range(HOLDS - 1):
        rule.planned(True, 1000)
        assert not rule.holding(1000)
    rule.planned(False, 1000)  # a plan that moves: the run starts again
    for _ in range(HOLDS - 1):
        rule.planned(True, 1000)
        assert not rule.holding(1000)
    rule.planned(True, 1000)
    assert not rule.holding(1010)  # the map grew by ``growth`` since the run began: progress
    for _ in range(HOLDS - 1):
        rule.planned(True, 1010)
        assert not rule.holding(1010)
    rule.planned(True, 1010)
    assert rule.holding(1010)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.integers(0, 4)), max_size=60))
def test_the_rule_fires_only_after_enough_flat_holds_and_once_per_growth(events):
    """Random runs of holds and moves on a map that grows by 0 to 4 cells a call (growth 3)."""
    rule = HoldRule(growth=3.0, stall_iterations=CONFIG.stall_iterations)
    known, run, fired_at = 1000, [], None
    for held, grow in events:
        rule.planned(held, known)
        run = [*run, known] if held else []
        known += grow
        fires = rule.holding(known)
        flat = [at for at in run if known - at < 3.0]
        if fires:
            assert len(flat) >= HOLDS and run[-HOLDS:] == flat[-HOLDS:]
            assert fired_at is None or known - fired_at >= 3.0  # once per growth of the map
            fired_at, run = known, []
