"""Built-in, seeded map generators: ``sparse``, ``dense``, ``office``, ``maze``, ``empty``.

Every generator is a pure function of the :class:`~sim.config.WorldConfig`: the same
seed gives the same polygons. Each keeps the start area free and leaves the free
space in one 4-connected piece by construction (obstacles keep a gap from each
other and from the walls; offices and mazes are connected through their doors).
:func:`sim.coverage.unreachable_regions` double-checks and reports any pocket.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from sim.config import WorldConfig

START_KEEPOUT = 45.0
"""Radius of the disc around the start point that no obstacle enters [map units]."""

MAX_ATTEMPTS = 400
"""Placement attempts per obstacle before the generator settles for fewer."""


def _blob(rng: np.random.Generator, centre: np.ndarray, size: float) -> Polygon:
    """A random obstacle of about ``size`` across: a box, an L, or a convex blob."""
    kind = rng.integers(3)
    half = size / 2
    if kind == 0:
        aspect = rng.uniform(0.4, 1.0)
        shape = box(-half, -half * aspect, half, half * aspect)
    elif kind == 1:
        arm = rng.uniform(0.3, 0.5) * size
        shape = Polygon([(-half, -half), (half, -half), (half, -half + arm), (-half + arm, -half + arm),
                         (-half + arm, half), (-half, half)])  # fmt: skip
    else:
        angles = np.sort(rng.uniform(0, 2 * np.pi, 9))
        radii = half * rng.uniform(0.6, 1.0, 9)
        hull = Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])).convex_hull
        assert isinstance(hull, Polygon)  # 9 random angles: never collinear
        shape = hull
    shape = shapely.affinity.rotate(shape, float(rng.uniform(0, 360)), origin=(0, 0))
    return shapely.affinity.translate(shape, *centre)


def _scatter(config: WorldConfig, count: int, sizes: tuple[float, float], gap: float) -> list[Polygon]:
    """Place up to ``count`` random obstacles, each ``gap`` clear of the others and the walls."""
    rng = np.random.default_rng(config.seed)
    inner = box(gap, gap, config.width - gap, config.height - gap)
    keepout = Point(config.start_point).buffer(START_KEEPOUT)
    placed: list[Polygon] = []
    for _ in range(count):
        for _attempt in range(MAX_ATTEMPTS):
            size = rng.uniform(*sizes)
            centre = rng.uniform([0, 0], [config.width, config.height])
            candidate = shapely.set_precision(_blob(rng, centre, size), 0.01)
            if not candidate.is_valid or not inner.contains(candidate) or candidate.intersects(keepout):
                continue
            if any(candidate.distance(other) < gap for other in placed):
                continue
            placed.append(candidate)
            break
    return placed


def sparse(config: WorldConfig) -> list[Polygon]:
    """A few large obstacles (about 40-110 across), like the paper's Fig. 3."""
    return _scatter(config, config.obstacles if config.obstacles is not None else 9, (40.0, 110.0), gap=14.0)


def dense(config: WorldConfig) -> list[Polygon]:
    """Many small obstacles (about 10-28 across), like the paper's Fig. 4."""
    return _scatter(config, config.obstacles if config.obstacles is not None else 70, (10.0, 28.0), gap=10.0)


WALL = 2.0
"""Wall thickness in offices and mazes [map units]."""

DOOR = 16.0
"""Door width in offices [map units]."""


def _pieces(geometry: shapely.Geometry) -> list[Polygon]:
    """The polygons of a (multi)polygon, dropping slivers."""
    parts = geometry.geoms if isinstance(geometry, MultiPolygon) else [geometry]
    return [part for part in parts if isinstance(part, Polygon) and part.area > 1.0]


def office(config: WorldConfig) -> list[Polygon]:
    """Rows of rooms on both sides of a corridor; each room has a door to it, some to a neighbour."""
    rng = np.random.default_rng(config.seed)
    width, height = config.width, config.height
    corridor = max(24.0, height * 0.1)
    low, high = height / 2 - corridor / 2, height / 2 + corridor / 2
    walls: list[BaseGeometry] = []
    for y_wall, y_far in ((low - WALL, 0.0), (high, float(height))):
        x = 0.0
        while x < width - 1:
            room = min(width - x, float(rng.uniform(70, 130)))
            if width - (x + room) < 40:
                room = width - x
            door = float(rng.uniform(x + 6, x + room - DOOR - 6))
            walls.append(box(x, y_wall, door, y_wall + WALL))
            walls.append(box(door + DOOR, y_wall, x + room, y_wall + WALL))
            if x + room < width:  # wall to the next room, sometimes with a door through it
                span = sorted((y_far, y_wall + (WALL if y_far < y_wall else 0.0)))
                wall: BaseGeometry = box(x + room - WALL / 2, span[0], x + room + WALL / 2, span[1])
                if rng.random() < 0.5:
                    door_y = float(rng.uniform(span[0] + 6, span[1] - DOOR - 6))
                    wall = wall.difference(box(0, door_y, width, door_y + DOOR))
                walls.append(wall)
            x += room
    keepout = Point(config.start_point).buffer(START_KEEPOUT / 2)
    return [piece for wall in walls for piece in _pieces(wall.difference(keepout))]


def maze(config: WorldConfig) -> list[Polygon]:
    """A perfect maze (randomised depth-first search) of corridors about 64 cells wide."""
    rng = np.random.default_rng(config.seed)
    cell = 64.0
    cols, rows = max(1, int(config.width // cell)), max(1, int(config.height // cell))
    cell_w, cell_h = config.width / cols, config.height / rows
    open_edges: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    visited = {(0, 0)}
    stack = [(0, 0)]
    while stack:
        c, r = stack[-1]
        neighbours = [(c + dc, r + dr) for dc, dr in ((1, 0), (-1, 0), (0, 1), (0, -1))
                      if 0 <= c + dc < cols and 0 <= r + dr < rows and (c + dc, r + dr) not in visited]  # fmt: skip
        if not neighbours:
            stack.pop()
            continue
        nxt = neighbours[rng.integers(len(neighbours))]
        first, second = sorted(((c, r), nxt))
        open_edges.add((first, second))
        visited.add(nxt)
        stack.append(nxt)
    walls = []
    half = WALL / 2
    for c in range(cols):
        for r in range(rows):
            if c + 1 < cols and ((c, r), (c + 1, r)) not in open_edges:
                x = (c + 1) * cell_w
                walls.append(box(x - half, r * cell_h - half, x + half, (r + 1) * cell_h + half))
            if r + 1 < rows and ((c, r), (c, r + 1)) not in open_edges:
                y = (r + 1) * cell_h
                walls.append(box(c * cell_w - half, y - half, (c + 1) * cell_w + half, y + half))
    bounds = box(0, 0, config.width, config.height)
    return [piece for wall in walls for piece in _pieces(wall.intersection(bounds))]


def empty(config: WorldConfig) -> list[Polygon]:
    """No obstacles at all (tests and calibration)."""
    return []


GENERATORS: dict[str, Callable[[WorldConfig], list[Polygon]]] = {
    "sparse": sparse,
    "dense": dense,
    "office": office,
    "maze": maze,
    "empty": empty,
}


def generate(config: WorldConfig) -> list[Polygon]:
    """The obstacles of ``config``'s generator, deterministic in ``config.seed``."""
    return GENERATORS[config.generator](config)
