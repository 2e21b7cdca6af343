"""From a scenario to a ready world: obstacles, start positions, and their checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import pdist, squareform

from planner.types import Points2D
from sim.config import PackConfig, WorldConfig
from sim.connectivity import bottleneck_edge
from sim.coverage import Region, unreachable_regions
from sim.mapgen import generate
from sim.scenario import Scenario, ScenarioError
from sim.world import World, WorldError, validate_obstacle


@dataclass(frozen=True)
class Setup:
    """A scenario made concrete.

    Attributes:
        scenario: what it was built from.
        world: the ground truth.
        starts: ``(N, 2)`` robot start positions [map units].
        unreachable: free pockets the start area cannot reach (excluded from coverage).
    """

    scenario: Scenario
    world: World
    starts: Points2D
    unreachable: list[Region]


def build_world(config: WorldConfig, source: str = "<scenario>") -> World:
    """The generator's obstacles plus the scenario's own ``polygons``, validated."""
    polygons = list(generate(config))
    for index, outline in enumerate(config.polygons):
        try:
            polygons.append(validate_obstacle(outline, index, config.width, config.height))
        except WorldError as error:
            raise ScenarioError(f"{source}: [map] polygons: {error}") from None
    return World(config.width, config.height, tuple(polygons))


def default_formation(pack: PackConfig, centre: tuple[float, float]) -> Points2D:
    """``(N, 2)``: a compact grid of ``pack.count`` robots, ``pack.spacing`` apart, centred on ``centre``."""
    columns = math.ceil(math.sqrt(pack.count))
    index = np.arange(pack.count)
    grid = np.column_stack([index % columns, index // columns]).astype(float)
    grid -= grid.mean(axis=0)
    return np.asarray(centre, float) + grid * pack.spacing


def check_starts(starts: Points2D, world: World, scenario: Scenario, source: str) -> None:
    """Raise :class:`ScenarioError` for a robot off the map, in an obstacle, overlapping, or a split pack."""
    radius = scenario.pack.radius
    key = "[pack] starts" if scenario.pack.starts is not None else "[pack] default formation"
    for index, (x, y) in enumerate(starts):
        if not (radius <= x <= world.width - radius and radius <= y <= world.height - radius):
            raise ScenarioError(
                f"{source}: {key}[{index}] = [{x:g}, {y:g}]: robot leaves the {world.width}x{world.height} map"
            )
    clearance = world.clearance(starts)
    for index in np.flatnonzero(clearance < radius):
        x, y = starts[index]
        raise ScenarioError(f"{source}: {key}[{index}] = [{x:g}, {y:g}]: robot overlaps an obstacle")
    if len(starts) > 1:
        distances = squareform(pdist(starts))
        np.fill_diagonal(distances, np.inf)
        i, j = np.unravel_index(np.argmin(distances), distances.shape)
        if distances[i, j] < 2 * radius:
            raise ScenarioError(
                f"{source}: {key}[{min(i, j)}] and [{max(i, j)}]: robots overlap "
                f"({distances[i, j]:.3g} apart, need >= 2*radius = {2 * radius:g})"
            )
    edge = bottleneck_edge(starts)
    if edge > scenario.comm.range:
        raise ScenarioError(
            f"{source}: {key}: starting pack is not connected under [comm] range = {scenario.comm.range:g} "
            f"(it needs {edge:.3g})"
        )


def prepare(scenario: Scenario, source: str = "<scenario>") -> Setup:
    """Build the world and start positions of ``scenario`` and check them."""
    world = build_world(scenario.world, source)
    if scenario.pack.starts is not None:
        starts = np.asarray(scenario.pack.starts, dtype=float)
    else:
        starts = default_formation(scenario.pack, scenario.world.start_point)
    check_starts(starts, world, scenario, source)
    return Setup(scenario, world, starts, unreachable_regions(world, starts))
