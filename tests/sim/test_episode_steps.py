"""``Episode.reset`` / ``step``: ``run()`` is built on them, and a caller can drive them."""

from __future__ import annotations

import numpy as np
import pytest

from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare


def _setup(iterations: int = 5):
    return prepare(load_scenario("paper-sparse").replace(run={"max_iterations": iterations}))


def test_stepping_by_hand_gives_what_run_gives():
    ran = Episode(_setup()).run()
    episode = Episode(_setup())
    step = episode.reset()
    assert (step.iteration, step.done, step.plan) == (0, False, None)
    iterations = [step.iteration]
    while not step.done:
        step = episode.step()
        iterations.append(step.iteration)
        assert step.plan is not None and step.motion is not None
    assert iterations == list(range(6))
    assert step.termination == "max iterations" == episode.summary.termination
    assert step.coverage == episode.summary.coverage_final
    assert episode.summary.deterministic() == ran.deterministic()


def test_a_reset_episode_runs_again_from_the_start_and_gives_the_same_result():
    episode = Episode(_setup(3))
    first = episode.run().deterministic()
    positions = episode.physics.positions.copy()
    step = episode.reset()
    assert step.iteration == 0 and not step.done
    np.testing.assert_array_equal(episode.physics.positions, episode.setup.starts)
    while not step.done:
        step = episode.step()
    assert episode.summary.deterministic() == first
    np.testing.assert_array_equal(episode.physics.positions, positions)


def test_reset_seeds_the_summary_and_step_refuses_outside_an_episode():
    episode = Episode(_setup(1))
    with pytest.raises(RuntimeError, match="not reset"):
        episode.step()
    assert episode.reset(seed=7).iteration == 0
    assert episode.summary.seed == 7
    episode.step()
    assert episode.done
    with pytest.raises(RuntimeError, match="done"):
        episode.step()


def test_a_given_plan_is_executed_instead_of_the_planner():
    episode = Episode(_setup(2))
    episode.reset()
    plan = episode.planner.plan(episode.belief, episode.physics.positions)
    step = episode.step(plan)
    assert step.plan is plan
    assert step.motion is not None
    np.testing.assert_allclose(episode.physics.positions, plan.targets, atol=episode.scenario.run.deviation_limit)
