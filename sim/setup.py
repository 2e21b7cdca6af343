"""From a scenario to a ready world: obstacles, start positions, and their checks.

A scenario's world comes from a built-in generator or, when ``[map] path`` is set,
from a map file (:mod:`sim.maps`). A relative ``path`` is resolved against the
folder of the scenario file named by ``source`` (the working directory when
``source`` is no file, e.g. the built-in default). Without ``[pack] starts``, a file
map's pack stands in a compact connected formation in its largest free region.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial.distance import cdist, pdist, squareform

from core.comm import make_comm_model
from core.grid import cells_of
from core.log import get_logger
from core.types import Mask, Points2D
from sim.config import PackConfig, WorldConfig
from sim.connectivity import bottleneck_edge
from sim.coverage import FOUR_CONNECTED, Region, footprint_share, reachable_mask, unreachable_regions
from sim.mapgen import generate
from sim.maps import FileMap, MapError, MapFrame, load_map, map_files
from sim.maps.raster import missing_or_special
from sim.scenario import SCENARIO_DIR, Scenario, ScenarioError
from sim.validate import check_base, check_world
from sim.world import World, WorldError, validate_obstacle

FORMATION_CLEARANCE = 1.5
"""Clearance beyond the robot radius a placed start position keeps from obstacles [map units]."""

FORMATION_LINK = 0.9
"""A placed robot is within this fraction of R_c of an earlier one, so the pack starts connected."""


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
    frame: MapFrame | None = None
    """For a map file: its coordinates <-> world coordinates; None for a generated map."""
    footprint_share: float | None = None
    """For a map file: the share of the reachable free cells the pack's footprint can get within
    R_s of (:func:`sim.coverage.footprint_share`); None for a generated map."""


log = get_logger(__name__)


def map_file(config: WorldConfig, source: str = "<scenario>") -> Path:
    """``[map] path`` resolved: absolute, or relative to the scenario file's folder (else the CWD)."""
    assert config.path is not None
    path = Path(config.path).expanduser()
    if path.is_absolute():
        return path
    for scenario_file in (Path(source), SCENARIO_DIR / f"{source}.toml"):
        if scenario_file.suffix == ".toml" and scenario_file.is_file():
            return scenario_file.parent / path
    return path


def input_files(config: WorldConfig, source: str = "<scenario>") -> list[Path]:
    """The files building the world of ``config`` reads (none for a generator): no output may be one of them."""
    return [] if config.path is None else map_files(map_file(config, source))


def load_file_map(config: WorldConfig, source: str = "<scenario>") -> FileMap:
    """The map file ``[map] path`` as a world; errors name the file (or the key, for a missing file)."""
    path = map_file(config, source)
    if not path.is_file():
        raise MapError(f"{source}: [map] path = {config.path!r}: {missing_or_special(path)} ({path})")
    return load_map(path, config, str(path))


def build_world(config: WorldConfig, source: str = "<scenario>", base: World | None = None) -> World:
    """The generator's obstacles (or ``base``'s, a loaded map) plus the scenario's own ``polygons``, validated."""
    width, height = (base.width, base.height) if base is not None else (config.width, config.height)
    polygons = list(base.obstacles) if base is not None else list(generate(config))
    for index, outline in enumerate(config.polygons):
        try:
            polygons.append(validate_obstacle(outline, index, width, height))
        except WorldError as error:
            raise ScenarioError(f"{source}: [map] polygons: {error}") from None
    return World(width, height, tuple(polygons), base.cells if base is not None else None)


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
    rows, cols = cells_of(starts, (world.height, world.width))
    for index in np.flatnonzero(world.occupied_mask[rows, cols]).tolist():
        x, y = starts[index]
        raise ScenarioError(f"{source}: {key}[{index}] = [{x:g}, {y:g}]: robot overlaps an obstacle (occupied cell)")
    clearance = world.clearance(starts)
    for index in np.flatnonzero(clearance < radius).tolist():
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
    comm = scenario.comm
    model = make_comm_model(comm.monitored, comm.range, world.obstacle_union, comm.radio)
    edge = bottleneck_edge(starts, model.pair_costs(starts))  # the disc's cost: the R_c the pack needs
    if model.margin_of(edge) < 0:
        raise ScenarioError(
            f"{source}: {key}: starting pack is not connected under [comm] range = {scenario.comm.range:g} "
            f"(it needs {edge:.3g})"
        )


def free_region(world: World, centre: tuple[float, float] | None) -> tuple[Mask, np.ndarray, tuple[float, float]]:
    """The 4-connected free region holding ``centre`` (None: the largest one), its clearance, and a centre.

    Returns:
        ``(H, W)`` region mask; ``(H, W)`` distance from each cell centre to the nearest
        cell outside the region or the map [map units]; ``centre``, or the region's cell
        of greatest clearance.
    """
    labels, count = ndimage.label(~world.occupied_mask, structure=FOUR_CONNECTED)
    if count == 0:
        raise ScenarioError("the map has no free cell")
    if centre is not None:
        rows, cols = cells_of(np.asarray([centre], float), labels.shape)
        label = int(labels[rows[0], cols[0]])
        if label == 0:
            raise ScenarioError(f"[map] start = [{centre[0]:g}, {centre[1]:g}]: an occupied cell; give a free point")
    else:
        label = int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
    region = labels == label
    clearance = ndimage.distance_transform_edt(np.pad(region, 1))[1:-1, 1:-1]
    if centre is None:
        row, col = np.unravel_index(int(np.argmax(clearance)), clearance.shape)
        centre = (col + 0.5, row + 0.5)
    return region, clearance, centre


def formation_in_region(scenario: Scenario, world: World, centre: tuple[float, float] | None) -> Points2D:
    """``(N, 2)`` a connected formation in the free region of ``centre`` (None: the largest region).

    The compact grid of :func:`default_formation` when it fits there; otherwise
    robots are placed one by one at the free cells nearest the centre that keep
    ``spacing`` from the others and stay within ``FORMATION_LINK * R_c`` of one.
    """
    pack = scenario.pack
    region, clearance, centre = free_region(world, centre)
    needed = pack.radius + FORMATION_CLEARANCE
    grid = default_formation(pack, centre)
    inside = np.all((grid >= 0) & (grid < (world.width, world.height)), axis=1)
    if inside.all():
        rows, cols = cells_of(grid, region.shape)
        if region[rows, cols].all() and np.all(world.clearance(grid) >= needed):
            return grid
    rows, cols = np.nonzero(region & (clearance - 1 >= needed))  # the edt is between cell centres
    candidates = np.column_stack([cols, rows]) + 0.5
    candidates = candidates[np.argsort(np.linalg.norm(candidates - centre, axis=1), kind="stable")]
    placed: list[np.ndarray] = []
    for _robot in range(pack.count):
        if placed:
            nearest = cdist(candidates, np.asarray(placed)).min(axis=1)
            order = np.flatnonzero((nearest >= pack.spacing) & (nearest <= FORMATION_LINK * scenario.comm.range))
        else:
            order = np.arange(len(candidates))
        chosen = _first_clear(world, candidates, order, needed)
        if chosen is None:
            raise ScenarioError(
                f"[pack] default formation: no room for {pack.count} robots {pack.spacing:g} apart "
                f"near [{centre[0]:g}, {centre[1]:g}]; give [pack] starts"
            )
        placed.append(candidates[chosen])
    return np.asarray(placed)


CLEARANCE_BATCH = 256
"""Candidates whose exact clearance :func:`_first_clear` computes at once."""


def _first_clear(world: World, candidates: np.ndarray, order: np.ndarray, needed: float) -> int | None:
    """The first candidate in ``order`` at least ``needed`` from every obstacle, or None.

    The candidates come from the cell raster, which misses obstacles smaller than a cell
    (a map file's single-pixel speckle at ``scale`` < 1), so the exact distance decides; it is
    computed along ``order`` in batches that double, until one passes, not for the first few only.
    """
    begin, size = 0, CLEARANCE_BATCH
    while begin < len(order):
        batch = order[begin : begin + size]
        clear = np.flatnonzero(world.clearance(candidates[batch]) >= needed)
        if len(clear):
            return int(batch[clear[0]])
        begin, size = begin + size, 2 * size
    return None


def prepare(scenario: Scenario, source: str = "<scenario>") -> Setup:
    """Build the world and start positions of ``scenario`` and check them."""
    file_map = load_file_map(scenario.world, source) if scenario.world.path is not None else None
    world = build_world(scenario.world, source, file_map.world if file_map is not None else None)
    check_world(scenario, world.width, world.height, source)
    if scenario.pack.starts is not None:
        starts = np.asarray(scenario.pack.starts, dtype=float)
    elif file_map is not None:
        starts = _file_map_formation(scenario, world, source)
    else:
        starts = default_formation(scenario.pack, scenario.world.start_point)
    check_starts(starts, world, scenario, source)
    check_base(scenario, world.width, world.height, world.obstacle_union, starts, source)
    frame = file_map.frame if file_map is not None else None
    unreachable = unreachable_regions(world, starts)
    log.info("world of %s: %dx%d, %d obstacles (%s), %d robots; %d unreachable free pockets", source, world.width,
             world.height, len(world.obstacles), scenario.world.path or f"generator {scenario.world.generator}",
             len(starts), len(unreachable))  # fmt: skip
    share = _footprint_share(scenario, world, starts, source) if file_map is not None else None
    return Setup(scenario, world, starts, unreachable, frame, share)


def _footprint_share(scenario: Scenario, world: World, starts: Points2D, source: str) -> float:
    """:func:`sim.coverage.footprint_share` at the planner's margins, with a warning when it is
    below the coverage target: the run would end with "no reachable frontier" short of it."""
    planner, scale = scenario.planner, scenario.world.scale
    keep_off = scenario.pack.radius + planner.clearance + planner.simplify_tolerance + 0.5
    occupied = world.occupied_mask  # with the cells the map file's obstacle pixels touch (World.cells)
    share = footprint_share(occupied, reachable_mask(world, starts), starts, keep_off, scenario.sensing.range)
    if share < scenario.run.coverage_target:
        log.warning(
            "%s: [map] scale = %g: passages narrower than about %.0f map units (%.3g pixels) are closed to the "
            "pack's footprint (radius + clearance + the planner's outline tolerance), so it can get within R_s of "
            "at most %.0f %% of the reachable free space, below [run] coverage_target = %g; raise [map] scale%s",
            source, scale, 2 * keep_off - 1, (2 * keep_off - 1) / scale, 100 * share,
            scenario.run.coverage_target,
            "" if scenario.world.despeckle else ", or set [map] despeckle if specks block them",
        )  # fmt: skip
    return share


def _file_map_formation(scenario: Scenario, world: World, source: str) -> Points2D:
    centre = scenario.world.start
    if centre is not None:
        x, y = centre
        if not (0 < x < world.width and 0 < y < world.height):
            raise ScenarioError(f"{source}: [map] start = [{x:g}, {y:g}]: outside the {world.width}x{world.height} map")
        rows, cols = cells_of(np.asarray([centre], float), (world.height, world.width))
        if world.occupied_mask[rows[0], cols[0]]:
            raise ScenarioError(f"{source}: [map] start = [{x:g}, {y:g}]: an occupied cell; give a free point")
    try:
        return formation_in_region(scenario, world, centre)
    except ScenarioError as error:
        raise ScenarioError(f"{source}: {error}") from None
