"""Scripted scenarios: every file in scenarios/ with an [expect] table is a regression test.

Add a scenario with, for example::

    [expect]
    coverage = 0.9        # reach this coverage ...
    by_iteration = 300    # ... no later than this iteration
    max_violations = 0    # connectivity violations allowed (on the physics positions)
    max_reconnect_s = 10  # with [[events]]: the longest time_to_reconnect_s allowed

and this test runs it to that coverage and checks the promise, plus that no robot
ever ends up inside an obstacle.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.loop import Episode
from sim.physics import Physics
from sim.scenario import SCENARIO_DIR, load_scenario
from sim.setup import prepare

SCRIPTED = sorted(p for p in SCENARIO_DIR.glob("*.toml") if load_scenario(p).expect.coverage is not None)


class ClearanceProbe:
    """A disturbance hook that only watches: the smallest obstacle clearance seen."""

    def __init__(self, world) -> None:
        self.world = world
        self.smallest = np.inf

    def __call__(self, step: int, physics: Physics) -> None:
        if step % 5 == 0:
            self.smallest = min(self.smallest, float(self.world.clearance(physics.positions).min()))


def test_the_paper_scenarios_are_scripted():
    assert {p.stem for p in SCRIPTED} >= {"paper-sparse", "paper-dense"}


@pytest.mark.slow
@pytest.mark.parametrize("path", SCRIPTED, ids=[p.stem for p in SCRIPTED])
def test_scenario_meets_its_expectations(path):
    scenario = load_scenario(path)
    expect = scenario.expect
    limit = expect.by_iteration or scenario.run.max_iterations
    scenario = scenario.replace(run={"coverage_target": expect.coverage, "max_iterations": limit})
    setup = prepare(scenario, str(path))
    probe = ClearanceProbe(setup.world)
    summary = Episode(setup, disturbance=probe).run()
    assert summary.coverage_final >= expect.coverage, summary
    assert summary.termination == "coverage target reached", summary
    assert summary.connectivity_violations <= expect.max_violations
    if scenario.events:  # every scripted fault's network rejoined, in time
        times = [event["time_to_reconnect_s"] for event in summary.events]
        assert all(time is not None for time in times), summary.events
        if expect.max_reconnect_s is not None:
            assert max(times) <= expect.max_reconnect_s, summary.events
    else:
        assert summary.disconnected_by_event_steps is None and summary.events is None
    # pymunk may overlap a robot with an obstacle by one substep of travel, never more
    bound = scenario.pack.max_speed * scenario.run.physics_dt / scenario.run.physics_substeps
    assert probe.smallest >= scenario.pack.radius - bound - 0.06
