"""``pack_v0``: the pack as a PettingZoo ``ParallelEnv``, one agent per robot.

``from packexplore.envs.pack_v0 import parallel_env``, then ``env = parallel_env(**kwargs)``
with :class:`~packexplore.envs.shielded.ShieldedPack`'s keywords plus ``cell_reward`` and
``distance_cost``; as PettingZoo's own environments, the module is the environment's name.

* agents ``robot_0`` ... ``robot_{N-1}``; every agent acts every step;
* an agent's action: its robot's target, ``(2,)`` in map fractions; an agent that gives none
  asks to stay;
* an agent's observation: the shared belief map and positions, and ``robot``, its index;
* the joint action goes through the same shield as the Gymnasium env;
* an agent's reward: ``cell_reward`` per cell the pack newly explored minus ``distance_cost``
  per map unit *its* robot travelled;
* all agents terminate at the coverage target and are truncated at the iteration limit,
  and then leave ``agents``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from packexplore.envs.gym_env import COVERAGE_TARGET, observation_space
from packexplore.envs.shielded import Reward, ShieldedPack, check_arguments
from sim.scenario import Scenario

Observation = dict[str, Any]


class PackParallelEnv(ParallelEnv[str, Observation, np.ndarray]):
    """The pack with one PettingZoo agent per robot (module docstring); arguments as ``PackEnv``'s."""

    metadata: dict[str, Any] = {"name": "pack_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(
        self,
        scenario: str | Scenario = "paper-sparse",
        overrides: Mapping[str, Mapping[str, Any]] | None = None,
        random_map: bool = False,
        max_steps: int | None = None,
        cell_reward: float = Reward.cell_reward,
        distance_cost: float = Reward.distance_cost,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: pack_v0 renders nothing; give None")
        self.render_mode = None
        self.pack = ShieldedPack(scenario, overrides, random_map=random_map, max_steps=max_steps,
                                 reward=Reward(cell_reward, distance_cost))  # fmt: skip
        self.possible_agents = [f"robot_{index}" for index in range(self.pack.count)]
        self.agents: list[str] = []
        shared = observation_space(self.pack).spaces
        # one space object per agent, returned every time (PettingZoo seeds and compares them)
        self.observation_spaces = {agent: spaces.Dict({**shared, "robot": spaces.Discrete(self.pack.count)})
                                   for agent in self.possible_agents}  # fmt: skip
        self.action_spaces = {agent: spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
                              for agent in self.possible_agents}  # fmt: skip
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The shared belief and positions, and the agent's robot index."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The agent's robot's target, ``(2,)`` in map fractions."""
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Observation], dict[str, dict[str, Any]]]:
        """A new episode; ``seed`` seeds the map draw (``random_map``); None goes on from the last seed."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.pack.reset(self._rng)
        self.agents = list(self.possible_agents)
        info = self.pack.info()
        return self._observations(), {agent: dict(info) for agent in self.agents}

    def step(self, actions: dict[str, np.ndarray]) -> tuple[
        dict[str, Observation], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]
    ]:  # fmt: skip
        """Every robot's target through the shield, one planning iteration, sense."""
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions={actions!r}: expected a dict of agent -> (2,) target")
        unknown = sorted(set(actions) - set(self.possible_agents))
        if unknown:
            raise ValueError(f"actions for {unknown[0]!r}: no such agent; agents: {', '.join(self.possible_agents)}")
        shapes = {agent: np.shape(action) for agent, action in actions.items()}
        wrong = [agent for agent, shape in shapes.items() if shape != (2,)]
        if wrong:
            raise ValueError(f"actions[{wrong[0]!r}] has shape {shapes[wrong[0]]}; expected (2,): a target in map "
                             "fractions")  # fmt: skip
        here = self.pack.episode.physics.positions / np.asarray(self.pack.size, float)
        joint = np.array([actions.get(agent, here[index]) for index, agent in enumerate(self.possible_agents)],
                         dtype=np.float64).reshape(-1, 2)  # fmt: skip
        outcome = self.pack.step(joint)
        agents = self.agents
        terminated = outcome.step.termination == COVERAGE_TARGET
        truncated = outcome.step.done and not terminated
        observations = self._observations()
        rewards = {agent: self.pack.reward_of(outcome, self._index(agent)) for agent in agents}
        info = self.pack.info(outcome)
        infos = {agent: {**info, "shield_shift": float(info["shield_shift"][self._index(agent)])} for agent in agents}
        if outcome.step.done:
            self.agents = []
        return (observations, rewards, dict.fromkeys(agents, terminated), dict.fromkeys(agents, truncated), infos)

    def _index(self, agent: str) -> int:
        return self.possible_agents.index(agent)

    def _observations(self) -> dict[str, Observation]:
        shared = self.pack.observation()
        return {agent: {**shared, "robot": self._index(agent)} for agent in self.agents}


def parallel_env(**kwargs: Any) -> PackParallelEnv:
    """The PettingZoo environment, as ``pettingzoo.<family>.<name>.parallel_env(**kwargs)`` makes theirs."""
    check_arguments(PackParallelEnv, kwargs, "parallel_env")
    return PackParallelEnv(**kwargs)
