"""``PackEnv``: the pack as one Gymnasium agent that commands every robot's target.

Made with ``gymnasium.make("packexplore.envs:packexplore/Pack-v0", **kwargs)``, the
keywords being :class:`~packexplore.envs.shielded.ShieldedPack`'s plus ``cell_reward`` and
``distance_cost``. Observation, action, shield and reward: ``packexplore/envs/shielded.py``.

* ``terminated``: the scenario's coverage target is reached;
* ``truncated``: the iteration limit (``max_steps``, else the scenario's ``[run] max_iterations``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from packexplore.envs.shielded import Reward, ShieldedPack, check_arguments
from sim.scenario import Scenario

Observation = dict[str, Any]

COVERAGE_TARGET = "coverage target reached"


def observation_space(pack: ShieldedPack) -> spaces.Dict:
    """The belief map and the positions (``ShieldedPack.observation``)."""
    width, height = pack.size
    corner = np.tile(np.array([width, height], dtype=np.float32), (pack.count, 1))
    return spaces.Dict({
        "belief": spaces.Box(0, 2, shape=(height, width), dtype=np.uint8),
        "positions": spaces.Box(0.0, corner, dtype=np.float32),
    })  # fmt: skip


class PackEnv(gym.Env[Observation, np.ndarray]):
    """One agent commands the pack: an action is ``(N, 2)`` targets in map fractions.

    Args:
        scenario: a named scenario, a scenario file, or a Scenario.
        overrides: scenario keys to change, by table (``ShieldedPack``).
        random_map: a new generated map at each reset.
        max_steps: the iteration limit; None keeps the scenario's.
        cell_reward: reward per newly explored cell.
        distance_cost: cost per map unit travelled.
        render_mode: None only (the recording is the project's viewer).
    """

    metadata: dict[str, Any] = {"render_modes": []}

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
            raise ValueError(f"render_mode={render_mode!r}: PackEnv renders nothing; give None")
        self.pack = ShieldedPack(scenario, overrides, random_map=random_map, max_steps=max_steps,
                                 reward=Reward(cell_reward, distance_cost))  # fmt: skip
        self.observation_space = observation_space(self.pack)
        self.action_space = spaces.Box(0.0, 1.0, shape=(self.pack.count, 2), dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """A new episode; ``seed`` seeds the map draw (``random_map``) and nothing else varies."""
        super().reset(seed=seed)
        self.pack.reset(self.np_random)
        return self.pack.observation(), self.pack.info()

    def step(self, action: np.ndarray) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Shield the targets, execute them for one planning iteration, sense."""
        outcome = self.pack.step(action)
        terminated = outcome.step.termination == COVERAGE_TARGET
        truncated = outcome.step.done and not terminated
        return self.pack.observation(), self.pack.reward_of(outcome), terminated, truncated, self.pack.info(outcome)


def make_env(**kwargs: Any) -> PackEnv:
    """``gymnasium.make``'s entry point: :class:`PackEnv`, with an unknown keyword a ``ValueError``
    naming it (Gymnasium would pass on Python's ``TypeError``)."""
    check_arguments(PackEnv, kwargs, "gymnasium.make")
    return PackEnv(**kwargs)
