"""Learning-environment speed: steps per second of a random policy (README, "Learning environments").

``python -m bench env [--scenario paper-sparse] [--size 0] [--robots 0] [--steps 60] [--episodes 3]``

Runs the README's random-policy loop on the Gymnasium env (``gymnasium.make`` by id) and
on the PettingZoo ``parallel_env`` for ``--episodes`` episodes of at most ``--steps``
steps each, and prints the median steps per second, the median wall time of a step and
the share of it spent in the shield's projection; and the same rate in CPU time of the
process, which a loaded machine inflates less. ``--size`` overrides the map's width
and height (0: the scenario's), ``--robots`` the pack size (0: the scenario's).
One step is one planning iteration: shield, trajectory, physics to the targets, sensing.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import gymnasium

from packexplore.envs.pack_v0 import parallel_env
from planner.shield import Shield


def _timed_shield(totals: list[float]) -> Callable[[], None]:
    """Accumulate the wall time of every ``Shield.project`` call into ``totals[0]``; returns the undo."""
    project = Shield.project

    def timed(self: Shield, *args: Any) -> Any:
        began = time.perf_counter()
        try:
            return project(self, *args)
        finally:
            totals[0] += time.perf_counter() - began

    Shield.project = timed  # type: ignore[method-assign]

    def undo() -> None:
        Shield.project = project  # type: ignore[method-assign]

    return undo


def gym_episode(env: gymnasium.Env[Any, Any], seed: int) -> int:
    """The README's loop: random actions until the episode ends; returns the steps taken."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps, done = steps + 1, terminated or truncated
    return steps


def parallel_episode(env: Any, seed: int) -> int:
    """The same with one random agent per robot."""
    env.reset(seed=seed)
    for agent in env.possible_agents:
        env.action_space(agent).seed(seed)
    steps = 0
    while env.agents:
        env.step({agent: env.action_space(agent).sample() for agent in env.agents})
        steps += 1
    return steps


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench env")
    parser.add_argument("--scenario", default="paper-sparse")
    parser.add_argument("--size", type=int, default=0)
    parser.add_argument("--robots", type=int, default=0)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args(argv)
    overrides: dict[str, dict[str, Any]] = {}
    if args.size:
        overrides["map"] = {"width": args.size, "height": args.size}
    if args.robots:
        overrides["pack"] = {"count": args.robots}
    kwargs = {"scenario": args.scenario, "overrides": overrides, "max_steps": args.steps}
    makers: dict[str, tuple[Callable[[], Any], Callable[[Any, int], int]]] = {
        "gymnasium": (lambda: gymnasium.make("packexplore.envs:packexplore/Pack-v0", **kwargs), gym_episode),
        "pettingzoo": (lambda: parallel_env(**kwargs), parallel_episode),
    }
    print(f"random policy on {args.scenario}{' ' + str(overrides) if overrides else ''}, "
          f"{args.episodes} episodes of at most {args.steps} steps")  # fmt: skip
    print(f"{'env':<11} {'steps/s':>8} {'ms/step':>8} {'shield %':>9} {'CPU steps/s':>12} {'steps':>6}")
    for name, (make, episode) in makers.items():
        env = make()
        rates, per_step, shares, cpu_rates, counts = [], [], [], [], []
        for seed in range(args.episodes):
            shield = [0.0]
            undo = _timed_shield(shield)
            began, cpu_began = time.perf_counter(), time.process_time()
            try:
                steps = episode(env, seed)
            finally:
                undo()
            wall, cpu = time.perf_counter() - began, time.process_time() - cpu_began
            rates.append(steps / wall)
            per_step.append(1e3 * wall / steps)
            shares.append(100 * shield[0] / wall)
            cpu_rates.append(steps / cpu)
            counts.append(steps)
        print(f"{name:<11} {statistics.median(rates):>8.1f} {statistics.median(per_step):>8.1f} "
              f"{statistics.median(shares):>9.1f} {statistics.median(cpu_rates):>12.1f} {sum(counts):>6}")  # fmt: skip
    return 0
