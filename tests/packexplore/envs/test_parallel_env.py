"""The PettingZoo environment: PettingZoo's own API and seed tests, and determinism."""

from __future__ import annotations

import numpy as np
import pytest

from tests.packexplore.envs.conftest import SMALL, require

require("gymnasium")
pettingzoo_test = require("pettingzoo.test")


def _env(**kwargs):
    from packexplore.envs.pack_v0 import parallel_env

    return parallel_env(overrides=SMALL, max_steps=3, **kwargs)


def test_pettingzoos_parallel_api_test_passes():
    pettingzoo_test.parallel_api_test(_env(random_map=True), num_cycles=10)


def test_pettingzoos_parallel_seed_test_passes():
    pettingzoo_test.parallel_seed_test(lambda: _env(random_map=True), num_cycles=3)


def _rollout(seed: int) -> list[tuple]:
    env = _env(random_map=True)
    observations, _ = env.reset(seed=seed)
    for agent in env.possible_agents:
        env.action_space(agent).seed(seed)
    world = [polygon.wkt for polygon in env.pack.setup.world.obstacles]
    trace = [(world, observations["robot_0"]["belief"].copy(), observations["robot_0"]["positions"].copy())]
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, _, _, infos = env.step(actions)
        shared = next(iter(observations.values()))
        trace.append((shared["belief"].copy(), shared["positions"].copy(), rewards, infos["robot_0"]["coverage"]))
    return trace


def test_seeded_episodes_are_deterministic_and_seeds_differ():
    first, second, other = _rollout(5), _rollout(5), _rollout(6)
    assert len(first) == len(second) == 4
    for a, b in zip(first, second, strict=True):
        assert all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b, strict=True))
    assert first[0][0] != other[0][0]  # another seed draws another map


def test_one_agent_per_robot_each_paying_its_own_distance():
    env = _env(distance_cost=1.0)
    observations, infos = env.reset(seed=0)
    assert env.agents == ["robot_0", "robot_1", "robot_2"]
    assert [observations[a]["robot"] for a in env.agents] == [0, 1, 2]
    here = env.pack.episode.physics.positions / 96
    moved = {"robot_0": (here[0] - (0.03, 0.03)).astype(np.float32)}  # the others give no action: they stay
    _, rewards, _, _, infos = env.step(moved)
    distance = env.pack.episode.travelled
    new_cells = infos["robot_0"]["new_cells"]
    for index, agent in enumerate(env.possible_agents):
        assert rewards[agent] == np.float64(new_cells - distance[index])
    assert distance[0] > 4 * max(distance[1], distance[2])
    assert infos["robot_0"]["connectivity_violations"] == 0


@pytest.mark.parametrize(
    ("kwargs", "actions", "message"),
    [
        ({"robots": 0}, None, r"parallel_env\(robots=...\): unknown argument; .*'count'"),
        ({"max_step": 3}, None, r"parallel_env\(max_step=...\): unknown argument; did you mean 'max_steps'"),
        ({}, {"robot_9": np.array([0.5, 0.5])}, r"actions for 'robot_9': no such agent"),
        ({}, [0.5, 0.5], r"actions=\[0.5, 0.5\]: expected a dict"),
        ({}, {"robot_0": np.array([0.5, 0.5, 0.5])}, r"actions\['robot_0'\] has shape \(3,\); expected \(2,\)"),
        ({}, {"robot_1": np.array([np.nan, 0.5])}, r"action holds nan"),
    ],
)
def test_bad_arguments_and_actions_are_a_clear_value_error(kwargs, actions, message):
    from packexplore.envs.pack_v0 import parallel_env

    with pytest.raises(ValueError, match=message):
        env = parallel_env(overrides=SMALL, **kwargs)
        env.reset(seed=0)
        env.step(actions)
