"""Maps from files: ROS ``map_server`` YAML, bare PGM/PNG images, HouseExpo JSON.

Each format has a loader (a :class:`MapLoader`) that reads its file into an
:class:`~sim.maps.raster.OccupancyRaster`; :func:`sim.maps.raster.world_from_raster`
turns any raster into a :class:`~sim.world.World`. :func:`load_map` does both,
choosing the loader by the file's suffix. Every failure is a one-line
:class:`~sim.maps.raster.MapError` (a :class:`~sim.scenario.ScenarioError`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Protocol

from core.log import get_logger
from sim.config import WorldConfig
from sim.maps.houseexpo import load_houseexpo
from sim.maps.image import load_image
from sim.maps.raster import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    FileMap,
    MapError,
    MapFrame,
    OccupancyRaster,
    despeckled,
    world_from_raster,
)  # fmt: skip
from sim.maps.ros import image_path, load_ros, write_map_saver

__all__ = [
    "FREE", "LOADERS", "OCCUPIED", "UNKNOWN", "FileMap", "MapError", "MapFrame", "MapLoader", "OccupancyRaster",
    "load_map", "load_raster", "map_files", "write_map_saver",
]  # fmt: skip


class MapLoader(Protocol):
    """Reads one map file format into a raster (row = y) in the file's own frame."""

    def __call__(self, path: Path, config: WorldConfig, source: str | None = None) -> OccupancyRaster: ...


LOADERS: dict[str, MapLoader] = {
    ".yaml": load_ros,
    ".yml": load_ros,
    ".pgm": load_image,
    ".png": load_image,
    ".json": load_houseexpo,
}
"""File suffix -> loader."""

log = get_logger(__name__)


def map_files(path: Path) -> list[Path]:
    """Every file loading the map at ``path`` reads: the file, and a map_server YAML's image."""
    image = image_path(path) if path.suffix.lower() in (".yaml", ".yml") else None
    return [path] if image is None else [path, image]


def load_raster(path: Path, config: WorldConfig, source: str | None = None) -> OccupancyRaster:
    """The raster of the map file at ``path``, read by the loader for its suffix."""
    loader = LOADERS.get(path.suffix.lower())
    if loader is None:
        raise MapError(f"{source or path}: unknown map format {path.suffix!r}; expected one of {', '.join(LOADERS)}")
    return loader(path, config, source)


def load_map(path: Path, config: WorldConfig, source: str | None = None) -> FileMap:
    """Load the map file at ``path`` and build its world at ``config.scale`` map units per pixel."""
    began = time.perf_counter()
    raster = load_raster(path, config, source)
    if config.despeckle:
        raster = despeckled(raster, config.despeckle)
    read = time.perf_counter()
    loaded = world_from_raster(raster, config.scale)
    log.info("map %s: %dx%d pixels read in %.0f ms; %dx%d world, %d obstacles traced in %.0f ms", path,
             raster.cells.shape[1], raster.cells.shape[0], (read - began) * 1e3, loaded.world.width,
             loaded.world.height, len(loaded.world.obstacles), (time.perf_counter() - read) * 1e3)  # fmt: skip
    return loaded
