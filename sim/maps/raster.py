"""From an occupancy raster to a world: cell states -> simplified, valid, hole-free polygons.

A raster is an ``(H, W)`` grid of ``UNKNOWN`` / ``FREE`` / ``OCCUPIED`` cells with
row = y (row 0 at the bottom, as everywhere in this project; loaders flip image
rows). Unknown cells lie outside the explorable world: they become obstacles just
like occupied ones, so the robots cannot cross them, the lidar stops on them, and
coverage (free cells 4-connected to the start) never counts them.

Polygons are traced exactly (the union of the obstacle cells' squares), simplified
with Douglas-Peucker at ``SIMPLIFY_TOLERANCE`` cells (so every cell is within one cell
of the result and the result within one cell of the cells), cut into pieces without holes,
and left to :func:`sim.world.convex_pieces` to split into convex parts for pymunk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from scipy import ndimage
from shapely.affinity import scale as scale_geometry
from shapely.geometry import LineString, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import split

from core.log import get_logger
from core.types import Grid, Mask, Points2D
from sim.scenario import ScenarioError
from sim.world import World

UNKNOWN = np.uint8(0)
FREE = np.uint8(1)
OCCUPIED = np.uint8(2)
"""Cell states of a raster (the same values the belief map uses)."""

MAX_PIXELS = 8192**2
"""Largest raster (and largest world, after ``scale``) a map file may give [cells]."""

SIMPLIFY_TOLERANCE = 0.75
"""Douglas-Peucker tolerance [raster cells]: a 45-degree staircase (inner corners 0.71 off
the diagonal) becomes a straight wall, and no outline moves by a whole cell."""

SLIVER_AREA = 0.05
"""Pieces smaller than this after simplification are dropped [raster cells^2]."""

log = get_logger(__name__)


class MapError(ScenarioError):
    """A map file that cannot be used; ``str()`` is one line naming the file."""


def finite_number(value: object) -> float | None:
    """``value`` as a float if it is a finite int or float (not a bool, not an integer beyond float's range)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:  # an integer of 309 digits or more
        return None
    return number if math.isfinite(number) else None


def shown(value: object, limit: int = 40) -> str:
    """``repr(value)``, cut short: a file's value can be a 4000-digit integer or a long list."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def missing_or_special(path: Path) -> str:
    """Why ``path`` (not a regular file) cannot be read: ``'no such file'``, or what it is instead."""
    try:
        exists = path.exists()
    except OSError as error:  # a name too long, say
        return f"cannot be read ({error.strerror})"
    return "not a regular file (a directory or a device); expected a map file" if exists else "no such file"


def check_size(width: int, height: int, source: str) -> None:
    """Refuse a raster of more than ``MAX_PIXELS`` cells before anything is decoded."""
    if width < 1 or height < 1 or width * height > MAX_PIXELS:
        raise MapError(f"{source}: size {width}x{height}: at most 8192x8192 = {MAX_PIXELS} pixels are accepted")


@dataclass(frozen=True)
class MapFrame:
    """Where a file's coordinates (metres for ROS and HouseExpo, pixels for images) sit in the world.

    ``world = (R(-yaw) (p - origin) / resolution - offset) * scale``: the lower-left
    corner of the raster's pixel ``(row, col) = offset`` (in row = y order) is the
    world's ``(0, 0)``.

    Attributes:
        resolution: file units per pixel (ROS ``resolution`` [m]).
        origin: ``(x, y, yaw)`` of the raster's lower-left corner in file units (ROS ``origin``).
        scale: map units per pixel.
        offset: ``(col, row)`` of the raster cell at the world's lower-left corner (after cropping).
    """

    resolution: float = 1.0
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    offset: tuple[int, int] = (0, 0)

    def _rotation(self) -> np.ndarray:
        cos, sin = np.cos(self.origin[2]), np.sin(self.origin[2])
        return np.array([[cos, -sin], [sin, cos]])

    def to_world(self, points: Points2D) -> Points2D:
        """``(N, 2)`` file coordinates -> world coordinates [map units]."""
        local = (np.asarray(points, float) - self.origin[:2]) @ self._rotation()  # R(-yaw) p, row-vector form
        return (local / self.resolution - self.offset) * self.scale

    def to_file(self, points: Points2D) -> Points2D:
        """``(N, 2)`` world coordinates [map units] -> file coordinates."""
        local = (np.asarray(points, float) / self.scale + self.offset) * self.resolution
        return local @ self._rotation().T + self.origin[:2]


@dataclass(frozen=True)
class OccupancyRaster:
    """What a loader reads: cell states and where they sit.

    Attributes:
        cells: ``(H, W)`` states ``UNKNOWN``/``FREE``/``OCCUPIED``, row = y (row 0 at the bottom).
        frame: the file's coordinates (``scale`` 1, ``offset`` 0 until :func:`world_from_raster`).
        source: the file, for messages.
    """

    cells: Grid
    frame: MapFrame
    source: str


@dataclass(frozen=True)
class FileMap:
    """A map file made into a world.

    Attributes:
        world: the ground truth [map units].
        frame: file coordinates <-> world coordinates.
        raster: the cropped raster the world was traced from, row = y; raster cell
            ``(r, c)`` covers world ``[c, c+1) x [r, r+1)`` times ``frame.scale``.
    """

    world: World
    frame: MapFrame
    raster: OccupancyRaster


def _row_runs(mask: Mask) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal horizontal runs of True: ``(rows, first_cols, end_cols)``, end exclusive."""
    padded = np.zeros((mask.shape[0], mask.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    steps = np.diff(padded, axis=1)
    rows, starts = np.nonzero(steps == 1)
    _rows, ends = np.nonzero(steps == -1)  # row-major order pairs each start with its end
    return rows, starts, ends


def trace_cells(mask: Mask) -> list[Polygon]:
    """The union of the True cells' unit squares, exactly, as valid polygons [cells]."""
    rows, starts, ends = _row_runs(mask)
    if len(rows) == 0:
        return []
    union = shapely.union_all(shapely.box(starts, rows, ends, rows + 1))
    return _polygons(union)


def _polygons(geometry: shapely.Geometry) -> list[Polygon]:
    """The non-empty polygons in ``geometry``, however nested (lines and points dropped)."""
    if isinstance(geometry, Polygon):
        return [geometry] if not geometry.is_empty else []
    if hasattr(geometry, "geoms"):
        return [part for item in geometry.geoms for part in _polygons(item)]
    return []


def without_holes(polygon: Polygon) -> list[Polygon]:
    """Cut ``polygon`` along vertical lines through its holes until no piece has one.

    A polygon with holes is fine for shapely and for the constrained Delaunay
    split, but anything drawing ``exterior`` alone would fill the free space inside.
    """
    done, todo = [], [polygon]
    while todo:
        piece = todo.pop()
        if not piece.interiors:
            done.append(piece)
            continue
        x = _hole_x(piece)
        _, y_min, _, y_max = piece.bounds
        cut = split(piece, LineString([(x, y_min - 1), (x, y_max + 1)]))
        todo.extend(part for part in _polygons(cut) if part.area > 0)
    return done


def _hole_x(piece: Polygon) -> float:
    """An x strictly inside the first hole's x-range, away from its vertices."""
    xs = np.unique(np.asarray(piece.interiors[0].coords)[:, 0])
    if len(xs) == 1:
        return float(xs[0])
    gaps = np.diff(xs)
    widest = int(np.argmax(gaps))
    return float(xs[widest] + gaps[widest] / 2)


MAX_ERROR = 1.0
"""No part of a simplified obstacle lies further than this from its cells, and no cell further
than this from the obstacle [cells]."""


def obstacle_polygons(mask: Mask, tolerance: float = SIMPLIFY_TOLERANCE) -> list[Polygon]:
    """Simplified, valid, hole-free polygons covering the True cells, within ``MAX_ERROR`` of them [cells].

    Why within: GEOS's Douglas-Peucker result for a traced polygon is kept when every traced
    vertex lies within ``tolerance`` of the segment that replaced it (:func:`_keeps_tolerance`),
    or failing that when it still comes within ``MAX_ERROR`` of every cell (:func:`_reaches`);
    otherwise its rings are simplified as closed lines (:func:`_simplified_rings`), kept under
    the first test, and else the traced polygon is kept as it is. Under the first test, moving
    each point of the traced outline onto its segment (by at most ``tolerance``) deforms it into
    the simplified one, so a point further than ``tolerance`` from both outlines is inside both
    or outside neither: every cell is within ``tolerance`` < ``MAX_ERROR`` of the result. Clipping
    to ``MAX_ERROR`` around the cells then bounds the other side; slivers dropped are tiny.
    """
    height, width = mask.shape
    bounds = box(0, 0, width, height)
    pieces: list[Polygon] = []
    outlines = trace_cells(mask)
    kept = {"simplified": 0, "simplified as rings": 0, "as traced": 0}
    for traced in outlines:
        simple: BaseGeometry = _simplified(traced, tolerance)
        how = "simplified"
        if not (_keeps_tolerance(traced, simple, tolerance) or _reaches(traced, simple)):
            simple, how = _simplified_rings(traced, tolerance), "simplified as rings"
            if not _keeps_tolerance(traced, simple, tolerance):
                simple, how = traced, "as traced"
        kept[how] += 1
        # Douglas-Peucker bounds the error along the outline; GEOS's dropped ring start (see
        # _simplified_rings) need not, so clipping makes "no part beyond one cell" hold exactly.
        simple = simple.intersection(traced.buffer(MAX_ERROR))
        for part in _polygons(simple.intersection(bounds)):
            if part.area > SLIVER_AREA:
                pieces.extend(p for p in without_holes(part) if p.area > SLIVER_AREA)
    log.debug("traced %d outlines in a %dx%d mask (%s) into %d hole-free pieces", len(outlines), width, height,
              ", ".join(f"{count} {how}" for how, count in kept.items()), len(pieces))  # fmt: skip
    return [shapely.normalize(piece) for piece in pieces]


def _simplified(traced: Polygon, tolerance: float) -> BaseGeometry:
    """Douglas-Peucker at ``tolerance`` by GEOS, rings kept apart (the first choice)."""
    return shapely.simplify(traced, tolerance, preserve_topology=True)


def _simplified_rings(traced: Polygon, tolerance: float) -> BaseGeometry:
    """Douglas-Peucker at ``tolerance`` of each ring as a closed line, which keeps its first point.

    GEOS (3.12 on) lets a polygon's ring drop its first point after Douglas-Peucker when that
    point alone is within ``tolerance`` of the segment joining its neighbours; the points
    Douglas-Peucker had already dropped on either side are not checked again, so the joined
    segment can pass beyond one cell of the outline (1.11 cells in ``test_raster``'s
    regression example). A closed line keeps its endpoints, so this Douglas-Peucker keeps its bound.
    """
    rings = shapely.MultiLineString([ring.coords for ring in (traced.exterior, *traced.interiors)])
    lines = shapely.get_parts(shapely.simplify(rings, tolerance, preserve_topology=True))  # one per ring
    return Polygon(lines[0].coords, [line.coords for line in lines[1:]])


def _keeps_tolerance(traced: Polygon, simple: BaseGeometry, tolerance: float) -> bool:
    """Douglas-Peucker's bound: whether ``simple`` is a valid polygon whose rings keep some of
    ``traced``'s vertices, in order, and every dropped vertex is within ``tolerance`` of the segment
    between the kept ones around it."""
    if not isinstance(simple, Polygon) or not simple.is_valid or len(simple.interiors) != len(traced.interiors):
        return False
    rings = zip((traced.exterior, *traced.interiors), (simple.exterior, *simple.interiors), strict=True)
    for ring, simple_ring in rings:
        points = np.asarray(ring.coords)[:-1]
        keys, kept_keys = points @ [1, 1j], np.asarray(simple_ring.coords)[:-1] @ [1, 1j]  # exact
        sort = np.argsort(keys)
        found = np.searchsorted(keys[sort], kept_keys).clip(0, len(keys) - 1)
        if np.any(keys[sort][found] != kept_keys):  # a vertex that is not a traced one
            return False
        positions = sort[found]
        if np.count_nonzero(np.diff(positions, append=positions[0]) <= 0) != 1:  # not in cyclic order
            return False
        kept, index = np.sort(positions), np.arange(len(points))
        before = kept[np.searchsorted(kept, index, side="right") - 1]  # -1: the last, cyclically
        after = kept[np.searchsorted(kept, index) % len(kept)]
        if _segment_distances(points, points[before], points[after]).max() > tolerance + 1e-9:
            return False
    return True


def _reaches(traced: Polygon, simple: BaseGeometry) -> bool:
    """Whether ``simple`` is a valid polygon within ``MAX_ERROR`` of every cell of ``traced`` (up to rounding)."""
    if not isinstance(simple, Polygon) or not simple.is_valid:
        return False
    return bool(traced.difference(simple.buffer(MAX_ERROR)).area < 1e-9)


def _segment_distances(points: Points2D, starts: Points2D, ends: Points2D) -> np.ndarray:
    """Distance of each point to its segment ``starts[i]``-``ends[i]`` (a point if they coincide)."""
    direction = ends - starts
    length2 = np.einsum("ij,ij->i", direction, direction)
    along = np.einsum("ij,ij->i", points - starts, direction) / np.where(length2 > 0, length2, 1.0)
    nearest = starts + np.clip(along, 0.0, 1.0)[:, None] * direction
    return np.hypot(*(points - nearest).T)


def crop_to_known(raster: OccupancyRaster) -> tuple[Grid, tuple[int, int]]:
    """The raster cut to the bounding box of its free and occupied cells, and ``(col, row)`` of its corner."""
    known = raster.cells != UNKNOWN
    rows = np.flatnonzero(known.any(axis=1))
    cols = np.flatnonzero(known.any(axis=0))
    if len(rows) == 0:
        return raster.cells, (0, 0)
    return raster.cells[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1], (int(cols[0]), int(rows[0]))


def world_from_raster(raster: OccupancyRaster, scale: float = 1.0) -> FileMap:
    """Crop ``raster`` to its known cells, trace the obstacles and scale them to map units.

    Raises:
        MapError: no free cell, or a world larger than ``MAX_PIXELS`` after scaling.
    """
    if not np.any(raster.cells == FREE):
        raise MapError(f"{raster.source}: no free cell; the map needs somewhere to explore")
    cells, offset = crop_to_known(raster)
    rows, cols = cells.shape
    width, height = max(1, round(cols * scale)), max(1, round(rows * scale))
    if width * height > MAX_PIXELS:
        raise MapError(
            f"{raster.source}: scale = {scale:g} makes a {width}x{height} world; "
            f"at most {MAX_PIXELS} cells are accepted"
        )
    polygons = [scale_geometry(p, scale, scale, origin=(0, 0)) for p in obstacle_polygons(cells != FREE)]
    world_box = box(0, 0, width, height)
    polygons = [part for p in polygons for part in _polygons(p.intersection(world_box)) if part.area > SLIVER_AREA]
    # rounding the size may leave a strip beyond the raster: it is outside the map, so wall it off
    for strip in (box(cols * scale, 0, width, height), box(0, rows * scale, width, height)):
        if strip.area > SLIVER_AREA:
            polygons.append(strip)
    frame = MapFrame(raster.frame.resolution, raster.frame.origin, scale, offset)
    cropped = OccupancyRaster(cells, frame, raster.source)
    touched = touched_cells(cells != FREE, scale, width, height)
    return FileMap(World(width, height, tuple(polygons), touched), frame, cropped)


def touched_cells(obstacle: Mask, scale: float, width: int, height: int) -> Mask:
    """``(height, width)`` world cells that overlap an obstacle pixel of ``obstacle`` (row = y) at ``scale``.

    World cell ``(i, j)`` covers pixels ``[j / scale, (j + 1) / scale)`` by ``[i / scale, (i + 1) / scale)``;
    a cell beyond the raster (the strip :func:`world_from_raster`'s rounding walls off) counts as
    touched. Summed-area table, so any scale costs one pass.
    """
    rows, cols = obstacle.shape
    table = np.zeros((rows + 1, cols + 1), dtype=np.int64)
    table[1:, 1:] = obstacle.cumsum(axis=0).cumsum(axis=1)

    def spans(count: int, pixels: int) -> tuple[np.ndarray, np.ndarray]:
        index = np.arange(count)
        first = np.floor(index / scale + 1e-9).astype(np.int64).clip(0, pixels)
        end = np.ceil((index + 1) / scale - 1e-9).astype(np.int64).clip(0, pixels)
        return first, np.maximum(end, first)

    r0, r1 = spans(height, rows)
    c0, c1 = spans(width, cols)
    hits = table[np.ix_(r1, c1)] - table[np.ix_(r0, c1)] - table[np.ix_(r1, c0)] + table[np.ix_(r0, c0)]
    outside = (r1 <= r0)[:, np.newaxis] | (c1 <= c0)[np.newaxis, :]
    return np.asarray((hits > 0) | outside, dtype=bool)


EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)


def despeckled(raster: OccupancyRaster, pixels: int) -> OccupancyRaster:
    """``raster`` with its specks of at most ``pixels`` cells made free (``[map] despeckle``).

    An occupied speck is an 8-connected group of occupied cells none of which touches an unknown
    one, so the ragged edge of a mapped area stays an obstacle. An unknown speck is an 8-connected
    group of unknown cells whose every neighbour is free (and which is off the raster's edge), so
    an unknown pixel in a wall or at the mapped area's edge stays. Why: SLAM maps keep single hits
    of people and sensor noise in free space, and single cells no beam crossed (grey dots between
    far beams); the planner keeps its footprint clear of each by several cells, which closes
    doorways and whole rooms (``sim.maps`` README, "Doorways").
    """
    cells = raster.cells
    unknown_specks = _specks(cells == UNKNOWN, cells == OCCUPIED, pixels, keep_edge=True)  # beyond lies unknown
    occupied_specks = _specks(cells == OCCUPIED, cells == UNKNOWN, pixels, keep_edge=False)
    cleaned = np.where(unknown_specks | occupied_specks, FREE, cells).astype(np.uint8)
    log.info("%s: despeckle = %d made %d occupied and %d unknown pixels free", raster.source, pixels,
             np.count_nonzero(occupied_specks), np.count_nonzero(unknown_specks))  # fmt: skip
    return OccupancyRaster(cleaned, raster.frame, raster.source)


def _specks(group: Mask, keepers: Mask, pixels: int, keep_edge: bool) -> Mask:
    """The 8-connected groups of ``group`` cells of at most ``pixels`` that touch no ``keepers``
    cell (and, with ``keep_edge``, no edge of the raster)."""
    labels, count = ndimage.label(group, structure=EIGHT_CONNECTED)
    small = np.bincount(labels.ravel(), minlength=count + 1) <= pixels
    small[0] = False
    kept = ndimage.binary_dilation(keepers, structure=EIGHT_CONNECTED)
    if keep_edge:
        kept[[0, -1], :] = kept[:, [0, -1]] = True
    small[np.unique(labels[kept])] = False
    return np.asarray(small[labels], dtype=bool)
