"""The ground-truth world: polygon obstacles inside an m x n rectangle.

Only ``sim/`` sees this. The planners learn about it through the lidar alone.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.validation import explain_validity

from core.types import Mask

CONVEX_TOLERANCE = 1e-6
"""Area by which a polygon may fall short of its hull and still count as convex [map units^2]."""


class WorldError(ValueError):
    """An obstacle or map that cannot make a world; the message is one line."""


def validate_obstacle(vertices: object, index: int, width: float, height: float) -> Polygon:
    """Turn ``vertices`` into a valid polygon inside the map, or raise :class:`WorldError`.

    Invalid polygons are rejected, never repaired: a self-intersecting outline
    means the scenario says something other than what its author meant.
    """
    try:
        points = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError):
        raise WorldError(f"obstacle {index}: vertices {vertices!r} are not a list of [x, y] pairs") from None
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 3:
        raise WorldError(f"obstacle {index}: needs at least 3 [x, y] vertices, got {points.tolist()!r}")
    polygon = Polygon(points)
    if not polygon.is_valid:
        raise WorldError(f"obstacle {index}: invalid polygon ({explain_validity(polygon)}); give a simple outline")
    if polygon.area <= 0:
        raise WorldError(f"obstacle {index}: has zero area")
    if not box(0, 0, width, height).covers(polygon):
        raise WorldError(f"obstacle {index}: leaves the {width:g}x{height:g} map (bounds {polygon.bounds})")
    return shapely.normalize(polygon)


def convex_pieces(polygon: Polygon) -> list[Polygon]:
    """Split ``polygon`` into convex pieces whose union is exactly the polygon.

    ``pymunk.Poly`` silently takes the convex hull of its vertices, so a concave
    obstacle handed to it whole would fill its own notches.
    """
    if polygon.convex_hull.area - polygon.area <= CONVEX_TOLERANCE and not polygon.interiors:
        return [polygon]
    triangles = shapely.constrained_delaunay_triangles(polygon)
    return [piece for piece in triangles.geoms if isinstance(piece, Polygon) and piece.area > CONVEX_TOLERANCE]


@dataclass(frozen=True)
class World:
    """A static map: ``obstacles`` inside ``[0, width] x [0, height]``.

    Attributes:
        width: m [map units = cells].
        height: n [map units = cells].
        obstacles: validated polygons [map units]; they may touch each other.
        cells: ``(H, W)`` cells a map file's obstacle pixels touch, or None (a generated map).
            Why: the outlines are simplified within one pixel of the raster, which can leave the
            centre of a thin wall's cell outside them (a one-pixel diagonal wall becomes a chain of
            half-pixel triangles), so the centre test alone would join rooms the wall seals.
    """

    width: int
    height: int
    obstacles: tuple[Polygon, ...] = field(default=())
    cells: Mask | None = field(default=None, compare=False, repr=False)

    @classmethod
    def from_vertices(cls, width: int, height: int, outlines: Iterable[object]) -> World:
        """Build a world from raw vertex lists, validating each obstacle."""
        polygons = tuple(validate_obstacle(v, i, width, height) for i, v in enumerate(outlines))
        return cls(width, height, polygons)

    @cached_property
    def obstacle_union(self) -> shapely.Geometry:
        """All obstacles as one prepared geometry, for fast point tests."""
        union = shapely.union_all(self.obstacles) if self.obstacles else shapely.GeometryCollection()
        shapely.prepare(union)
        return union

    @cached_property
    def occupied_mask(self) -> Mask:
        """``(H, W)`` True where the cell's centre lies inside an obstacle, or (a map file) the cell
        touches an obstacle pixel."""
        touched = self.cells if self.cells is not None else np.zeros((self.height, self.width), dtype=bool)
        if not self.obstacles:
            return touched.copy()
        cols, rows = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        return np.asarray(shapely.contains_xy(self.obstacle_union, cols, rows), dtype=bool) | touched

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """``(N,)`` distance from each ``(N, 2)`` point to the nearest obstacle (0 inside) [map units]."""
        if not self.obstacles:
            return np.full(len(points), np.inf)
        return np.asarray(shapely.distance(self.obstacle_union, shapely.points(points)), dtype=np.float64)

    def convex_pieces(self) -> list[Polygon]:
        """Every obstacle split into convex pieces, in obstacle order."""
        return [piece for polygon in self.obstacles for piece in convex_pieces(polygon)]
