"""ROS ``map_server`` maps: a small YAML file naming an image, as ``map_saver`` writes them.

Keys (a key that looks like a misspelt one is refused with a "did you mean" hint; any other
unknown key, such as ``frame_id``, is ignored with a warning, as map_server ignores it)::

    image: office.pgm        # required; relative to the YAML file's folder
    resolution: 0.05         # required; metres per pixel
    origin: [-10.0, -10.0, 0.0]   # pose of the lower-left pixel corner (x, y, yaw); default [0, 0, 0]
    negate: 0                # 1 (or true) swaps white/black; default 0
    occupied_thresh: 0.65    # default 0.65
    free_thresh: 0.196       # default 0.196; must be below occupied_thresh
    mode: trinary            # trinary (default) | scale | raw

Pixels follow map_server: the colour channels are averaged (alpha is not a colour),
``negate`` flips the value, ``p = (255 - value) / 255``; occupied (100) if
``p > occupied_thresh``, free (0) if ``p < free_thresh``, otherwise unknown (-1) in
``trinary``; in ``scale`` it is ``1 + 98 (p - free) / (occ - free)`` and a transparent
pixel is unknown; ``raw`` keeps the value itself, and values above 100 are unknown
(as in ROS 2). The world then treats occupancy >= ``OCCUPIED_VALUE`` as an obstacle,
0..49 as free and -1 as unknown (a boundary, see :mod:`sim.maps.raster`).
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

from core.log import get_logger
from core.types import Grid
from sim.config import WorldConfig
from sim.maps.image import read_pixels
from sim.maps.raster import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    MapError,
    MapFrame,
    OccupancyRaster,
    finite_number,
    missing_or_special,
    shown,
)  # fmt: skip
from sim.scenario import PARSE_FAILURES, parse_failure

log = get_logger(__name__)

MODES = ("trinary", "scale", "raw")
KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")

OCCUPIED_VALUE = 50
"""Occupancy (0-100) from which a cell is an obstacle of the world: at least as likely occupied as free."""

MAX_YAML_BYTES = 1 << 20
"""A map_server YAML is a few lines; anything larger than this is refused unread."""

MAP_SAVER = {"free": 254, "occupied": 0, "unknown": 205}
"""Pixel values ``map_saver`` writes (trinary, negate 0, thresholds 0.65 / 0.196)."""


def _number(data: dict[str, Any], key: str, default: float | None, source: str) -> float:
    value = data.get(key, default)
    if value is None:
        raise MapError(f"{source}: {key}: missing; expected a number")
    if isinstance(value, str):  # YAML 1.1 reads 5e-2 (no dot) as a string; ROS's yaml-cpp reads a number
        try:
            value = float(value.strip())
        except ValueError:
            raise MapError(f"{source}: {key} = {value!r}: expected a number") from None
    number = finite_number(value)
    if number is None:
        raise MapError(f"{source}: {key} = {shown(value)}: expected a finite number")
    return number


def read_yaml(path: Path, source: str) -> dict[str, Any]:
    """The YAML mapping at ``path``: a misspelt key refused, other unknown keys ignored with a warning.

    Why both: map_server reads the keys it knows and ignores the rest, so a file other tools wrote
    (``frame_id``, a comment key) must load; but ``resolutoin`` would silently fall back to a
    default, so a key close to a known one is a typo.
    """
    if not path.is_file():
        raise MapError(f"{source}: {missing_or_special(path)}")
    if path.stat().st_size > MAX_YAML_BYTES:
        raise MapError(f"{source}: {path.stat().st_size} bytes; a map_server YAML is at most {MAX_YAML_BYTES}")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        where = getattr(error, "problem_mark", None)
        line = f" at line {where.line + 1}" if where is not None else ""
        raise MapError(f"{source}: not valid YAML{line}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise MapError(f"{source}: cannot be read ({error})") from None
    except PARSE_FAILURES as error:
        raise MapError(f"{source}: not valid YAML ({parse_failure(error)})") from None
    if not isinstance(data, dict):
        raise MapError(f"{source}: expected a mapping of {', '.join(KEYS)}, got {type(data).__name__}")
    for key in data:
        if key not in KEYS:
            close = difflib.get_close_matches(str(key), KEYS, n=1)
            if close:
                raise MapError(f"{source}: unknown key {key!r}; did you mean {close[0]!r}?")
            log.warning("%s: key %r ignored (map_server reads only %s)", source, key, ", ".join(KEYS))
    return data


def load_ros(path: Path, config: WorldConfig, source: str | None = None) -> OccupancyRaster:
    """Read a map_server YAML and its image into a raster (row = y) in the YAML's metric frame."""
    source = source or str(path)
    data = read_yaml(path, source)
    image = data.get("image")
    if not isinstance(image, str) or not image:
        raise MapError(f"{source}: image = {image!r}: expected the image file name")
    resolution = _number(data, "resolution", None, source)
    if resolution <= 0:
        raise MapError(f"{source}: resolution = {resolution:g}: expected metres per pixel > 0")
    origin = data.get("origin", [0.0, 0.0, 0.0])
    if not (isinstance(origin, list) and len(origin) == 3):  # map_server requires all three
        raise MapError(f"{source}: origin = {origin!r}: expected [x, y, yaw], three numbers")
    pose = tuple(_number({f"origin[{i}]": v}, f"origin[{i}]", None, source) for i, v in enumerate(origin))
    negate = data.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapError(f"{source}: negate = {negate!r}: expected 0 or 1")
    occupied = _number(data, "occupied_thresh", 0.65, source)
    free = _number(data, "free_thresh", 0.196, source)
    for key, value in (("occupied_thresh", occupied), ("free_thresh", free)):
        if not 0 <= value <= 1:
            raise MapError(f"{source}: {key} = {value:g}: expected a fraction in [0, 1]")
    if free >= occupied:
        raise MapError(f"{source}: free_thresh = {free:g}: must be below occupied_thresh = {occupied:g}")
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(f"{source}: mode = {mode!r}: expected one of {', '.join(MODES)}")
    image_file = Path(image) if Path(image).is_absolute() else path.parent / image
    image_source = f"{source}: image = {image!r}"
    if not image_file.is_file():
        raise MapError(f"{image_source}: {missing_or_special(image_file)} ({image_file})")
    grey, alpha = read_pixels(image_file, image_source)
    values = occupancy_values(grey, alpha, mode, bool(negate), occupied, free)
    frame = MapFrame(resolution, (pose[0], pose[1], pose[2]))
    return OccupancyRaster(states_from_occupancy(values)[::-1].copy(), frame, source)


def image_path(path: Path) -> Path | None:
    """The image file a map_server YAML names, or None if the YAML does not name one it can be read for."""
    try:
        data = read_yaml(path, str(path))
    except MapError:
        return None
    image = data.get("image")
    if not isinstance(image, str) or not image:
        return None
    return Path(image) if Path(image).is_absolute() else path.parent / image


def occupancy_values(
    grey: np.ndarray, alpha: np.ndarray | None, mode: str, negate: bool, occupied: float, free: float
) -> np.ndarray:
    """``(H, W)`` int8 OccupancyGrid values (-1, 0..100) as map_server computes them, image rows kept.

    Args:
        grey: ``(H, W)`` mean of the colour channels, 0-255.
        alpha: ``(H, W)`` alpha channel 0-255, or None for an opaque image.
    """
    value = grey.astype(np.float32)
    if negate:
        value = 255 - value
    if mode == "raw":
        raw = np.rint(value)
        return np.where(raw <= 100, raw, -1).astype(np.int8)
    darkness = (255.0 - value) / 255.0
    result = np.full(grey.shape, -1, dtype=np.int8)
    if mode == "scale":
        ratio = (darkness - free) / (occupied - free)
        result = (1 + 98 * ratio).astype(np.int8, casting="unsafe")  # map_server truncates to int
        if alpha is not None:
            result[alpha == 0] = -1
    result[darkness > occupied] = 100
    result[darkness < free] = 0
    return result


def states_from_occupancy(values: np.ndarray) -> Grid:
    """``(H, W)`` raster states from OccupancyGrid values: -1 unknown, >= ``OCCUPIED_VALUE`` occupied."""
    states = np.where(values >= OCCUPIED_VALUE, OCCUPIED, FREE).astype(np.uint8)
    states[values < 0] = UNKNOWN
    return states


def write_map_saver(
    cells: Grid, path: Path, resolution: float = 0.05, origin: tuple[float, float] = (0.0, 0.0)
) -> Path:
    """Save ``(H, W)`` states (row = y) as ``map_saver`` does: ``path`` (YAML) and a P5 PGM beside it.

    Returns:
        The PGM's path.
    """
    pixels = np.full(cells.shape, MAP_SAVER["unknown"], dtype=np.uint8)
    pixels[cells == FREE] = MAP_SAVER["free"]
    pixels[cells == OCCUPIED] = MAP_SAVER["occupied"]
    image_path = path.with_suffix(".pgm")
    Image.fromarray(pixels[::-1]).save(image_path, format="PPM")
    path.write_text(
        f"image: {image_path.name}\nresolution: {resolution}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        encoding="utf-8",
    )
    return image_path
