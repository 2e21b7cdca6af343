"""HouseExpo floor plans: a JSON file whose ``verts`` outline the free space in metres.

Only two keys are read (the others, e.g. ``id``, ``room_num``, ``room_category``,
are the data set's metadata and ignored)::

    {"verts": [[x, y], ...], "bbox": {"min": [x, y], "max": [x, y]}}

The plan is drawn at ``[map] pixels_per_metre``: a pixel whose centre lies inside
the ``verts`` polygon is free, every other pixel occupied, with a border of
``BORDER`` occupied pixels so the outer wall is a real obstacle. The file's
``(x, y)`` keep their orientation (y up); HouseExpo's own renderer draws y
downwards, so its pictures are this map mirrored top to bottom.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from sim.config import WorldConfig
from sim.maps.raster import (
    FREE,
    MAX_PIXELS,
    OCCUPIED,
    MapError,
    MapFrame,
    OccupancyRaster,
    check_size,
    finite_number,
    missing_or_special,
    shown,
)  # fmt: skip
from sim.scenario import PARSE_FAILURES, parse_failure

BORDER = 1
"""Occupied pixels added around the plan's bounding box."""

MAX_JSON_BYTES = 16 << 20
"""Largest HouseExpo file read; the data set's files are a few kilobytes."""


def _pair(value: Any, what: str, source: str) -> tuple[float, float]:
    numbers = [finite_number(v) for v in value] if isinstance(value, list) and len(value) == 2 else []
    if len(numbers) != 2 or numbers[0] is None or numbers[1] is None:
        raise MapError(f"{source}: {what} = {shown(value)}: expected [x, y] in metres")
    return numbers[0], numbers[1]


def read_plan(path: Path, source: str) -> tuple[BaseGeometry, tuple[float, float], tuple[float, float]]:
    """The free-space outline and the ``bbox`` corners ``(min, max)`` of a HouseExpo file [m].

    The outline is a polygon, or what ``make_valid`` makes of a self-touching one
    (a multipolygon, say); the raster only asks which pixel centres lie inside.
    """
    if not path.is_file():
        raise MapError(f"{source}: {missing_or_special(path)}")
    if path.stat().st_size > MAX_JSON_BYTES:
        raise MapError(f"{source}: {path.stat().st_size} bytes; at most {MAX_JSON_BYTES} are read")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise MapError(f"{source}: not valid JSON (line {error.lineno}: {error.msg})") from None
    except (OSError, UnicodeDecodeError) as error:
        raise MapError(f"{source}: cannot be read ({error})") from None
    except PARSE_FAILURES as error:
        raise MapError(f"{source}: not valid JSON ({parse_failure(error)})") from None
    if not isinstance(data, dict) or "verts" not in data:
        raise MapError(f"{source}: expected a HouseExpo object with 'verts' and 'bbox'")
    verts = data["verts"]
    if not isinstance(verts, list) or len(verts) < 3:
        raise MapError(f"{source}: verts: expected at least 3 [x, y] vertices in metres")
    outline: BaseGeometry = Polygon([_pair(v, f"verts[{i}]", source) for i, v in enumerate(verts)])
    if not outline.is_valid:
        outline = shapely.make_valid(outline)  # the data set's outlines are traced, and a few touch themselves
    if outline.area <= 0:
        raise MapError(f"{source}: verts: the outline has no area")
    bbox = data.get("bbox")
    if bbox is None:
        x0, y0, x1, y1 = outline.bounds
        return outline, (x0, y0), (x1, y1)
    if not isinstance(bbox, dict) or "min" not in bbox or "max" not in bbox:
        raise MapError(f"{source}: bbox = {bbox!r}: expected {{'min': [x, y], 'max': [x, y]}}")
    low, high = _pair(bbox["min"], "bbox.min", source), _pair(bbox["max"], "bbox.max", source)
    if not (low[0] < high[0] and low[1] < high[1]):
        raise MapError(f"{source}: bbox: min {list(low)} must lie below and left of max {list(high)}")
    return outline, low, high


def load_houseexpo(path: Path, config: WorldConfig, source: str | None = None) -> OccupancyRaster:
    """Draw a HouseExpo plan at ``config.pixels_per_metre`` into a raster (row = y) in metres."""
    source = source or str(path)
    outline, low, high = read_plan(path, source)
    resolution = 1.0 / config.pixels_per_metre
    where = f"{source} at pixels_per_metre = {config.pixels_per_metre:g}"
    spans = [(high[axis] - low[axis]) / resolution for axis in (0, 1)]
    if not all(math.isfinite(span) and span < MAX_PIXELS for span in spans):  # math.ceil(inf) raises
        raise MapError(f"{where}: size {spans[0]:.3g}x{spans[1]:.3g} pixels: at most 8192x8192 = {MAX_PIXELS} "
                       "pixels are accepted")  # fmt: skip
    cols, rows = (math.ceil(span - 1e-9) + 2 * BORDER for span in spans)
    check_size(cols, rows, where)
    origin = (low[0] - BORDER * resolution, low[1] - BORDER * resolution, 0.0)
    xs = origin[0] + (np.arange(cols) + 0.5) * resolution
    ys = origin[1] + (np.arange(rows) + 0.5) * resolution
    shapely.prepare(outline)
    inside = shapely.contains_xy(outline, xs[np.newaxis, :], ys[:, np.newaxis])  # (rows, cols) by broadcasting
    cells = np.where(inside, FREE, OCCUPIED).astype(np.uint8)
    return OccupancyRaster(cells, MapFrame(resolution, origin), source)
