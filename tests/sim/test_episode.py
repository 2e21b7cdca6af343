"""End to end: the loop, the monitor, the guard, determinism (slow ones are marked)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.loop import Episode
from sim.physics import Physics
from sim.scenario import ScenarioError, load_scenario
from sim.setup import prepare


def _short(name: str = "paper-sparse", **run: object):
    return load_scenario(name).replace(run={"max_iterations": 12, **run})


def test_short_run_stays_connected_and_counts_what_it_did():
    setup = prepare(_short())
    summary = Episode(setup).run()
    assert summary.iterations == 12
    assert summary.termination == "max iterations"
    assert summary.connectivity_violations == 0
    assert summary.min_link_margin > 0
    assert summary.nlp.solves == 12
    assert summary.path_length_total == pytest.approx(sum(summary.path_length_per_robot))
    assert summary.path_length_total > 0
    assert 0 < summary.coverage_final < 1
    assert summary.sim_time > 0


def test_same_seed_gives_the_same_summary():
    first = Episode(prepare(_short(max_iterations=6))).run().deterministic()
    second = Episode(prepare(_short(max_iterations=6))).run().deterministic()
    assert first == second


def test_a_pushed_robot_halts_the_pack_without_breaking_a_link():
    setup = prepare(_short(max_iterations=8))

    def push(step: int, physics: Physics) -> None:
        if step == 30:  # mid-way through the first move
            physics.bodies[0].position = tuple(np.asarray(physics.bodies[0].position) + (1.8, 0.0))

    summary = Episode(setup, disturbance=push).run()
    assert summary.halts >= 1
    assert summary.connectivity_violations == 0


def test_a_small_comm_range_raises_the_margins_to_what_a_halt_needs():
    scenario = load_scenario("paper-sparse").replace(comm={"range": 25.0}, run={"max_iterations": 3})
    episode = Episode(prepare(scenario))
    halt_slack = 2 * (scenario.run.deviation_limit + scenario.pack.max_speed * scenario.run.physics_dt)
    config = episode.planner_config
    assert config.transit_margin * 25.0 >= halt_slack - 1e-9
    # the detour slack (link range below transit range) keeps its size in map units
    assert (config.margin - config.transit_margin) * 25.0 == pytest.approx(0.04 * 35.0)
    assert episode.run().connectivity_violations == 0


def test_the_default_comm_range_keeps_the_configured_margins():
    scenario = load_scenario("paper-sparse")
    assert Episode(prepare(scenario)).planner_config == scenario.planner


def test_a_comm_range_below_the_physical_minimum_is_refused():
    # refused when the scenario is parsed, so `check` refuses it too
    expected = (
        r"\[comm\] range = 35 with \[run\] deviation_limit = 15: a halt could break a link; "
        r"R_c must be >= 2\*\(deviation_limit"
    )
    with pytest.raises(ScenarioError, match=expected):
        load_scenario("paper-sparse").replace(run={"deviation_limit": 15.0})


def test_an_unknown_planner_is_refused():
    with pytest.raises(ScenarioError, match=r"\[run\] planner = 'teleport': expected one of fixed-base, frontier"):
        load_scenario("paper-sparse").replace(run={"planner": "teleport"})
