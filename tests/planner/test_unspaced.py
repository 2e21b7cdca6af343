"""The fallback walks a move back when its pack is sound but no convoy step is spaced (issue #11).

Soak 5 draw 278 (dense 276², map seed 8531, N 4, R_c 39, R_s 25, run seed 3306): from iteration
24 two robots stood 5.1 apart (the spacing is 5.0) with one's trail to the frontier running through
the other's spot and back, so every convoy step closed them to 3.8: ``convoy_move`` found no
spaced step toward any goal. The chain formed, so the fallback cleared its record, marked each
goal tried, and handed back after 4 goals ("4 goals tried", later "no untried reachable goal");
the loop's gather and unstick moved a third robot in and out for 280 iterations, at 0.555.
Before its first convoy step toward a goal the fallback now walks a recorded move back instead
(``Rewind._fallback``); that draw reaches 90 % at iteration 55.
"""

from __future__ import annotations

import numpy as np
import pytest

import planner.rewind as rewind_module
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.pack import PackPlanner
from planner.spec import PackSpec
from tests.planner.test_liveness import COMM, RADIUS, SENSING, SIZE, _clearance, _jump
from tests.planner.worlds import grid_scan


def test_a_sound_pack_with_no_spaced_convoy_step_walks_a_move_back(monkeypatch) -> None:
    occupied = np.zeros((SIZE, SIZE), dtype=bool)
    clearance = _clearance(occupied)
    planner = PackPlanner(PlannerConfig(rewind_after=2), PackSpec(COMM, SENSING, RADIUS))
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = np.array([[48.0, 48.0], [56.0, 48.0]])
    moved = False
    for _ in range(8):  # the loop explores and its moves are recorded
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        plan = planner.plan(belief, positions)
        assert plan.termination is None
        new = _jump(clearance, plan.paths)
        moved |= bool(np.abs(new - positions).max() > 1.0)
        positions = new
        if planner.rewind._moves and moved:
            break
    assert planner.rewind._moves, "the loop recorded no move"
    planner.rewind.growth = np.inf  # the window is flat: the fallback starts on the next calls
    monkeypatch.setattr(rewind_module, "convoy_move", lambda *args, **kwargs: None)  # no step is spaced
    for _ in range(4):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        planner.plan(belief, positions)
        if planner.rewind.phase is not None:
            break
    assert planner.rewind.phase == "rewind" and planner.motion in ("rewind", "gather")
    assert not planner.rewind._tried, "a goal was given up while there were moves to walk back"


@pytest.mark.slow
def test_soak_5_draw_278_reaches_its_target() -> None:
    from sim.loop import Episode
    from sim.scenario import load_scenario
    from sim.setup import prepare

    # the soak's draw (bench.soak._scenario), written out: ``bench`` is not installed under CI
    scenario = load_scenario(None).replace(
        map={"generator": "dense", "width": 276, "height": 276, "seed": 8531},
        pack={"count": 4}, comm={"range": 39.0}, sensing={"range": 25.0},
        run={"seed": 3306, "coverage_target": 0.9, "max_iterations": 90},
    )  # fmt: skip
    episode = Episode(prepare(scenario))
    state = episode.reset()
    while not state.done:
        state = episode.step()
    summary = episode.summary
    assert summary.connectivity_violations == 0
    assert summary.iterations_to_coverage["0.9"] is not None  # 55 with the rule; 0.555 at 300 without
