"""One shielded pack for the learning environments: a scenario's world, its episode, the shield.

Both environments (``packexplore.envs.gym_env`` and ``packexplore.envs.pack_v0``) drive
a :class:`ShieldedPack`; it holds no Gymnasium or PettingZoo type, so both read the same
observation, apply the same shield and pay the same reward.

* **Observation**: the pack's belief map and the robot positions (:meth:`ShieldedPack.observation`).
* **Action**: one target per robot, ``(N, 2)`` in map fractions ``(x / W, y / H)`` in [0, 1].
* **Shield**: the targets go through :class:`planner.shield.Shield`, then the run loop's
  trajectory stage, check and execution guard (``Episode.step``), so no action can
  disconnect the pack.
* **Reward** (:class:`Reward`): ``cell_reward`` per newly explored cell minus
  ``distance_cost`` per map unit the robots travelled in the step.
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from planner.shield import Shield, Shielded
from sim.loop import Episode, Step
from sim.scenario import Scenario, ScenarioError, load_scenario
from sim.setup import Setup, prepare

SUPPORTED_TABLES = frozenset({"name", "map", "pack", "sensing", "comm", "planner", "trajopt", "run", "expect"})
"""The scenario tables the environments model: a pack on its own, without a base station or
scripted events (issue #16's ``[base]`` and ``[[events]]``: the shield keeps no link to a base
and assumes a fixed pack)."""

MAP_DRAWS = 16
"""How many map seeds a random-map reset tries before it gives up (a draw whose start
area the generator could not keep free is refused by ``prepare``)."""


@dataclass(frozen=True)
class Reward:
    """The environments' reward: ``cell_reward * new_cells - distance_cost * distance``.

    Attributes:
        cell_reward: paid per newly explored cell: a reachable free cell of the world
            (``sim/coverage.py``) that the belief map knows for the first time [1/cell].
        distance_cost: paid per map unit that the robots travelled in the step, summed over
            the robots (PettingZoo: each agent pays its own robot's) [1/map unit].
    """

    cell_reward: float = 1.0
    distance_cost: float = 0.1

    def __post_init__(self) -> None:
        for name in ("cell_reward", "distance_cost"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
                raise ValueError(f"{name}={value!r}: expected a finite number")


@dataclass(frozen=True)
class Outcome:
    """What one shielded step did.

    Attributes:
        step: the episode's answer (coverage, done, termination, the plan and its motion).
        shielded: the shield's answer (requested and admitted targets).
        new_cells: newly explored cells (see :class:`Reward`).
        distance: ``(N,)`` how far each robot travelled [map units].
    """

    step: Step
    shielded: Shielded
    new_cells: int
    distance: npt.NDArray[np.float64]


class ShieldedPack:
    """A scenario's pack, stepped by requested targets through the shield.

    Args:
        scenario: a named scenario, a scenario file, or a :class:`~sim.scenario.Scenario`.
        overrides: scenario keys to change, by table, e.g. ``{"map": {"width": 96,
            "height": 96}, "pack": {"count": 3}}``.
        random_map: draw the generated map's seed at each reset (from the reset's random
            generator); False keeps the scenario's map.
        max_steps: the episode's iteration limit (``[run] max_iterations``); None keeps the scenario's.
        reward: the reward's weights.

    Raises:
        ScenarioError: a bad scenario or override (one line naming the key).
    """

    def __init__(
        self,
        scenario: str | Scenario = "paper-sparse",
        overrides: Mapping[str, Mapping[str, Any]] | None = None,
        *,
        random_map: bool = False,
        max_steps: int | None = None,
        reward: Reward = Reward(),
    ) -> None:
        if not isinstance(scenario, str | Scenario):
            raise ScenarioError(f"scenario={scenario!r}: expected a scenario name, a scenario file or a Scenario")
        if not isinstance(overrides, Mapping | None) or not all(
                isinstance(values, Mapping) for values in (overrides or {}).values()):
            raise ScenarioError(f"overrides={overrides!r}: expected tables of keys, e.g. {{'pack': {{'count': 3}}}}")
        if not isinstance(random_map, bool):
            raise ScenarioError(f"random_map={random_map!r}: expected True or False")
        base = load_scenario(scenario) if isinstance(scenario, str) else scenario
        changes = {table: dict(values) for table, values in (overrides or {}).items()}
        if max_steps is not None:
            changes.setdefault("run", {})["max_iterations"] = max_steps
        self.scenario = base.replace(source="environment", **changes) if changes else base
        check_supported(self.scenario)
        if random_map and self.scenario.world.path is not None:
            raise ScenarioError(f"random_map: the map is the file {self.scenario.world.path!r}; give a generated map")
        self.random_map = random_map
        self.reward = reward
        self.setup = prepare(self.scenario, "environment")
        self.episode = Episode(self.setup)
        self.shield = Shield(self.episode.planner_config, self.episode.spec)
        self._known = 0

    @property
    def count(self) -> int:
        """N, the robots."""
        return self.scenario.pack.count

    @property
    def size(self) -> tuple[int, int]:
        """``(W, H)`` of the map [map units = cells]."""
        return self.setup.world.width, self.setup.world.height

    def reset(self, rng: np.random.Generator) -> Step:
        """A new episode: a freshly drawn map when ``random_map``, the pack at its starts."""
        if self.random_map:
            self.setup = self._draw_setup(rng)
            self.episode = Episode(self.setup)
        step = self.episode.reset(seed=int(rng.integers(2**31)))
        self._known = self._explored()
        return step

    def step(self, action: npt.ArrayLike) -> Outcome:
        """Shield ``action`` (``(N, 2)`` map fractions) and execute it for one iteration."""
        episode = self.episode
        accepted = f"expected ({self.count}, 2) finite map fractions: a target per robot"
        try:
            given = np.asarray(action)
            fractions = given.astype(np.float64) if given.dtype.kind in "biuf" else None
        except ValueError:  # ragged
            fractions = None
        if fractions is None:
            raise ValueError(f"action {action!r}: {accepted}")
        if fractions.size != 2 * self.count:
            raise ValueError(f"action has shape {fractions.shape}; {accepted}")
        if not np.isfinite(fractions).all():  # the shield cannot project a NaN target anywhere
            raise ValueError(f"action holds {float(fractions[~np.isfinite(fractions)][0])!r}; {accepted}")
        requested = fractions.reshape(self.count, 2) * np.asarray(self.size, float)
        if episode.done:  # the coverage target was met at reset, or a step after the end: nothing moves
            held = Shielded(self.shield.hold(episode.physics.positions), requested, held=True)
            ended = Step(episode.iteration, episode.summary.coverage_final, True, episode.summary.termination)
            return Outcome(ended, held, 0, np.zeros(self.count))
        shielded = self.shield.project(episode.belief, episode.physics.positions, requested)
        travelled = episode.travelled.copy()
        step = episode.step(shielded.plan)
        known = self._explored()
        new_cells, self._known = known - self._known, known
        return Outcome(step, shielded, new_cells, episode.travelled - travelled)

    def reward_of(self, outcome: Outcome, robot: int | None = None) -> float:
        """The step's reward (:class:`Reward`); for one robot, its own distance cost."""
        distance = outcome.distance.sum() if robot is None else outcome.distance[robot]
        return float(self.reward.cell_reward * outcome.new_cells - self.reward.distance_cost * distance)

    def observation(self) -> dict[str, np.ndarray]:
        """``belief``: ``(H, W)`` uint8 cell states (0 unknown, 1 free, 2 occupied);
        ``positions``: ``(N, 2)`` float32 robot positions [map units]."""
        width, height = self.size
        positions = np.clip(self.episode.physics.positions, 0.0, (width, height)).astype(np.float32)
        return {"belief": self.episode.belief.cells.copy(), "positions": positions}

    def info(self, outcome: Outcome | None = None) -> dict[str, Any]:
        """What a step's ``info`` reports: coverage and links, and how much the shield changed the action.

        ``shield_shift`` ``(N,)`` and ``shield_shift_total``: how far the shield moved each
        requested target [map units]; ``shield_held``: no projection was found, the pack
        held; ``motion``: how the trajectory stage timed the move (``"fallback:prefix"``
        or ``"fallback:halt"``: cut short, so the pack stopped before the targets);
        ``reached``: every robot ended within ``[run] deviation_limit`` of its admitted
        target (False also when the execution guard halted the pack on the way).
        """
        episode = self.episode
        info: dict[str, Any] = {
            "iteration": episode.iteration,
            "coverage": episode.summary.coverage_final,
            "connectivity_violations": episode.monitor.violations,
        }
        if outcome is not None:
            shift = outcome.shielded.shift
            motion = outcome.step.motion
            info.update(
                shield_shift=shift, shield_shift_total=float(shift.sum()), shield_held=outcome.shielded.held,
                motion="" if motion is None else motion.method, reached=self._reached(outcome),
                new_cells=outcome.new_cells,
                distance=float(outcome.distance.sum()), termination=outcome.step.termination or "",
            )  # fmt: skip
        return info

    def _reached(self, outcome: Outcome) -> bool:
        gap = np.linalg.norm(self.episode.physics.positions - outcome.shielded.plan.targets, axis=1)
        return bool(gap.max(initial=0.0) <= self.scenario.run.deviation_limit)

    def _explored(self) -> int:
        return int(np.count_nonzero(self.episode.belief.known & self.episode.coverage.reachable))

    def _draw_setup(self, rng: np.random.Generator) -> Setup:
        for _ in range(MAP_DRAWS):
            scenario = self.scenario.replace(source="environment", map={"seed": int(rng.integers(2**31))})
            try:
                return prepare(scenario, "environment")
            except ScenarioError:
                continue
        raise ScenarioError(f"random_map: no start area free in {MAP_DRAWS} maps of {self.scenario.name!r}")


def check_arguments(factory: Callable[..., Any], kwargs: Mapping[str, Any], where: str) -> None:
    """A ``ValueError`` naming the first of ``kwargs`` that ``factory`` does not take, with a hint."""
    known = list(inspect.signature(factory).parameters)
    for name in kwargs:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"it takes {', '.join(known)}"
            raise ValueError(f"{where}({name}=...): unknown argument; {hint} (the pack's size: "
                             "overrides={'pack': {'count': N}})")  # fmt: skip


def check_supported(scenario: Scenario) -> None:
    """Raise :class:`ScenarioError` for what the shield cannot keep connected.

    The shield judges links with the disc model (as the pack planner's DFS does without a
    known-obstacle model) and keeps no link to a base station, so a scenario with another
    comm model, a base (``[base]``, or the ``fixed-base`` planner's implicit one) or scripted
    events is refused rather than run unshielded.
    """
    data = scenario.to_dict()
    for table in sorted(set(data) - SUPPORTED_TABLES):
        raise ScenarioError(f"environment: scenario {scenario.name!r} has [{table}]: the learning environments "
                            "drive a pack without a base station or scripted events; leave it out")  # fmt: skip
    comm = data.get("comm", {})
    for key in ("model", "monitor_model"):
        if comm.get(key, "disc") != "disc":
            raise ScenarioError(f"environment: [comm] {key} = {comm[key]!r}: the shield judges links with the "
                                "disc model only; give \"disc\"")  # fmt: skip
    if scenario.run.planner == "fixed-base":
        raise ScenarioError("environment: [run] planner = 'fixed-base' ties the pack to a base station, which "
                            "the environments do not model; give another planner (they do not plan)")

