"""The checks that span tables: one function, used by ``check``, ``run`` and every sweep key.

Each table checks its own fields (``__post_init__`` of the config dataclasses, and
:mod:`sim.scenario` refuses non-finite numbers); what needs two tables at once is
checked here, so that ``packexplore check`` accepts exactly what ``packexplore run``
runs. :func:`check_scenario` needs no map file and runs when a scenario is parsed
(also for every key of a sweep grid, before the first run); :func:`check_world`
runs once the world is built, when a map file's size is known.

Sizes are bounded by what one run can hold (the README states the same bounds):

- the map: at most ``MAX_CELLS`` = 8192^2 cells (``[map] width * height``, or a map
  file's raster at ``[map] scale``); the belief, coverage and clearance grids take
  about 30 bytes a cell, so 2 GB at the bound;
- the robots: at most ``sim.config.MAX_ROBOTS`` (256); the trajectory NLP and the pairwise distances
  grow as N^2;
- R_s: at most the map diagonal (a longer ray sees nothing more), so a scan has at
  most ``ceil(2 pi R_s)`` = 72,800 rays on the largest map.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from core.types import Points2D
from planner.spec import PackSpec, physical_margins
from sim.base import check_route
from sim.config import MAX_LENGTH
from sim.joins import check_join_reach
from sim.scenario import Scenario, ScenarioError


def check_scenario(scenario: Scenario, source: str) -> None:
    """Raise a one-line :class:`ScenarioError` for values that tables cannot check alone."""
    import planner.baselines  # noqa: F401  (registers population, frontier, fixed-base)
    from planner.interface import known_planners

    run, pack, world = scenario.run, scenario.pack, scenario.world
    planners = known_planners()
    if run.planner not in planners:
        raise ScenarioError(f"{source}: [run] planner = {run.planner!r}: expected one of {', '.join(planners)}")
    step_radius = scenario.planner.step_radius
    if step_radius is not None and step_radius > MAX_LENGTH:  # the planner bounds it below; lengths above here
        raise ScenarioError(f"{source}: [planner] step_radius = {step_radius:g}: expected a number in "
                            f"(0, {MAX_LENGTH:g}], or omit it for R_c")  # fmt: skip
    hop = scenario.planner.hop_scale * (step_radius if step_radius is not None else scenario.comm.range)
    if hop > MAX_LENGTH:  # a length like any other: beyond it the candidates' arithmetic overflows
        raise ScenarioError(f"{source}: [planner] hop_scale = {scenario.planner.hop_scale:g}: the hop "
                            f"hop_scale * step_radius = {hop:g}; expected at most {MAX_LENGTH:g}")  # fmt: skip
    step = pack.max_speed * run.physics_dt
    if step >= pack.radius:
        raise ScenarioError(
            f"{source}: [run] physics_dt = {run.physics_dt:g}: a robot would move max_speed*physics_dt = {step:g} "
            f"per step, expected below [pack] radius = {pack.radius:g} (so it cannot tunnel through a wall)"
        )
    # The margins grow with the physics (planner.spec.physical_margins); only an R_c below
    # the physical minimum is refused, here, so that `check` refuses what `run` would.
    ranges = [("[comm] range", scenario.comm.range)] + [
        (f"[[events]][{index}] range", event.range) for index, event in enumerate(scenario.events)
        if event.range is not None
    ]  # a comm_range event rebuilds the margins at its range (sim.loop), so it is checked alike
    for key, comm_range in ranges:
        try:
            spec = PackSpec(comm_range, scenario.sensing.range, pack.radius, scenario.comm.model)
            physical_margins(scenario.planner, spec, halt_slack(scenario))
        except ValueError as error:
            raise ScenarioError(
                f"{source}: {key} = {comm_range:g} with [run] deviation_limit = {run.deviation_limit:g}: "
                f"a halt could break a link; {str(error).split(': ', 1)[1]}"
            ) from None
    if world.path is None:
        check_sensing_range(scenario, world.width, world.height, source)
    check_events(scenario, source)
    base = scenario.base
    if base.present and base.speed >= FOLLOW_SPEED_FRACTION * pack.max_speed:
        raise ScenarioError(
            f"{source}: [base] speed = {base.speed:g}: expected below {FOLLOW_SPEED_FRACTION:g} * [pack] max_speed = "
            f"{FOLLOW_SPEED_FRACTION * pack.max_speed:g}, so that the pack can follow it"
        )
    if base.present and base.speed > 0 and run.planner not in FOLLOWS_SCHEDULES:
        raise ScenarioError(
            f"{source}: [run] planner = {run.planner!r} with a moving [base]: expected one of "
            f"{', '.join(FOLLOWS_SCHEDULES)} (the planners that keep a link to a moving base)"
        )


def halt_slack(scenario: Scenario) -> float:
    """How much further apart a halt can leave two linked robots than planned [map units]: both
    ends off by delta plus one step of travel, and a moving base drives on for that step."""
    run = scenario.run
    base_speed = scenario.base.speed if scenario.base.present else 0.0
    return 2 * (run.deviation_limit + (scenario.pack.max_speed + base_speed) * run.physics_dt)


FOLLOW_SPEED_FRACTION = 0.9
"""A moving base drives slower than this fraction of the robots' top speed: trajectories are timed
for 0.95 of it, and the pack needs some speed in hand to catch up after a halt."""

FOLLOWS_SCHEDULES = ("pack", "pack-paper", "fixed-base", "frontier")
"""Planners that take a moving base (``frontier`` keeps no link at all, so it takes any base)."""


def check_events(scenario: Scenario, source: str) -> None:
    """Events that name a robot the pack does not have, or a base the scenario does not have."""
    count = scenario.pack.count
    robots = count + sum(1 for event in scenario.events if event.kind == "robot_join")
    failed: dict[int, int] = {}  # robot -> the event that fails it
    for index, event in enumerate(scenario.events):
        where = f"{source}: [[events]][{index}]"
        joined_before = sum(
            1 for other in scenario.events[:index] if other.kind == "robot_join"
        )  # a joined robot may fail later; its index follows the pack's
        if event.robot is not None and event.robot >= count + joined_before:
            raise ScenarioError(f"{where} robot = {event.robot}: expected a robot index from 0 to "
                                f"{count + joined_before - 1} ([pack] count = {count})")  # fmt: skip
        if event.robot is not None:
            if event.robot in failed:
                raise ScenarioError(f"{where} robot = {event.robot}: [[events]][{failed[event.robot]}] already "
                                    "fails it; expected each robot to fail at most once")  # fmt: skip
            failed[event.robot] = index
            if len(failed) == robots:
                raise ScenarioError(f"{where} robot = {event.robot}: every robot would have failed; expected "
                                    "at least one to keep working")  # fmt: skip
        if event.kind in ("base_stop", "base_resume") and not scenario.base.present:
            raise ScenarioError(f"{where} kind = {event.kind!r}: needs a [base] table with a route")


def check_base(scenario: Scenario, width: float, height: float, obstacles: shapely.Geometry | None,
               starts: Points2D, source: str) -> None:  # fmt: skip
    """The base's route against the built world, the start pack's link to the base, and
    where robots join (inside the map, clear, within the radio's reach: ``sim/joins.py``)."""
    base = scenario.base
    if base.present:
        try:
            check_route(base, width, height, obstacles)
        except ValueError as error:
            raise ScenarioError(f"{source}: [base] {error}") from None
        first = np.asarray(base.route[0], dtype=np.float64)
        nearest = float(np.linalg.norm(np.asarray(starts, dtype=np.float64) - first, axis=1).min())
        if nearest > scenario.comm.range:
            raise ScenarioError(
                f"{source}: [base] route[0] = [{first[0]:g}, {first[1]:g}]: the starting pack is {nearest:.3g} from "
                f"the base; expected a robot within [comm] range = {scenario.comm.range:g}"
            )
    for index, event in enumerate(scenario.events):
        if event.position is not None:
            x, y = event.position
            radius = scenario.pack.radius
            if not (radius <= x <= width - radius and radius <= y <= height - radius):
                raise ScenarioError(f"{source}: [[events]][{index}] position = [{x:g}, {y:g}]: expected a point "
                                    f"inside the {width:g}x{height:g} map")  # fmt: skip
            if obstacles is not None and shapely.Point(x, y).distance(obstacles) < radius:
                raise ScenarioError(f"{source}: [[events]][{index}] position = [{x:g}, {y:g}]: expected a point "
                                    f"at least [pack] radius = {radius:g} from every obstacle")  # fmt: skip
            at_start = event.at == 0 or event.at_iteration == 0  # later, where the robots stand is not known here
            gap = float(np.linalg.norm(np.asarray(starts, dtype=np.float64) - (x, y), axis=1).min())
            if at_start and gap < 2 * radius:
                raise ScenarioError(f"{source}: [[events]][{index}] position = [{x:g}, {y:g}]: a robot starts "
                                    f"{gap:.3g} from it; expected at least 2 * [pack] radius = "
                                    f"{2 * radius:g}")  # fmt: skip
            check_join_reach(scenario, index, width, height, obstacles, starts, source)


def check_sensing_range(scenario: Scenario, width: int, height: int, source: str) -> None:
    """R_s at most the diagonal of a ``width`` x ``height`` map."""
    diagonal = math.hypot(width, height)
    if scenario.sensing.range > diagonal:
        raise ScenarioError(
            f"{source}: [sensing] range = {scenario.sensing.range:g}: expected at most the map diagonal "
            f"{diagonal:.0f} ({width}x{height} map)"
        )


def check_world(scenario: Scenario, width: int, height: int, source: str) -> None:
    """The checks that need the built world's size (a map file's is known only once loaded)."""
    check_sensing_range(scenario, width, height, source)
