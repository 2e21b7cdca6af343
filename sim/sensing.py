"""A 360-degree lidar built on pymunk segment queries.

The reference is pymunk's ``Space.segment_query_first`` (one call per ray, about
450k rays/s). :meth:`Lidar.scan` returns the same hits from one vectorised pass:
it evaluates Chipmunk's own ray-polygon test (``cpPolyShapeSegmentQuery`` and the
start-inside check of ``cpShapeSegmentQuery``) in numpy on the obstacle edges that
pymunk holds, restricted per robot to the edges within ``sensing_range`` (a ray of
that length cannot reach a farther edge). The tests compare both paths on random
worlds to 1e-9 in the hit fraction.
"""

from __future__ import annotations

import numpy as np
import pymunk

from core.types import Points2D, Scan
from sim.physics import OBSTACLE_CATEGORY

TINY = np.finfo(float).tiny
"""Chipmunk's ``CPFLOAT_MIN``: the smallest positive float, which guards its divisions."""

REACH_SLACK = 1e-6
"""Extra distance by which an edge still counts as within reach [map units]; keeping
a few edges too many costs nothing, dropping one that a ray touches would change a hit."""


class ObstacleEdges:
    """The edges of every obstacle polygon in a pymunk space, as Chipmunk stores them.

    Edge ``i`` of a polygon runs from vertex ``i - 1`` to vertex ``i`` with the outward
    unit normal ``normalize(rperp(v_i - v_{i-1}))``, exactly as ``cpPolyShape`` keeps its
    splitting planes. Only static ``pymunk.Poly`` shapes with radius 0 are supported
    (what :class:`sim.physics.Physics` builds).

    Attributes:
        starts: ``(E, 2)`` first vertex of each edge [map units].
        ends: ``(E, 2)`` second vertex (Chipmunk's plane point ``v0``) [map units].
        normals: ``(E, 2)`` outward unit normals.
        polygon: ``(E,)`` index of the polygon each edge belongs to.
    """

    def __init__(self, space: pymunk.Space, mask: int) -> None:
        starts, ends, owners = [], [], []
        for index, shape in enumerate(shape for shape in space.shapes if shape.filter.categories & mask):
            body = shape.body
            if (not isinstance(shape, pymunk.Poly) or shape.radius != 0 or body is None
                    or body.body_type != pymunk.Body.STATIC):
                raise TypeError(f"obstacle shape {shape!r}: the lidar handles static polygons of radius 0 only")
            vertices = np.array([tuple(body.local_to_world(v)) for v in shape.get_vertices()], dtype=float)
            starts.append(np.roll(vertices, 1, axis=0))
            ends.append(vertices)
            owners.append(np.full(len(vertices), index))
        self.starts = np.concatenate(starts) if starts else np.zeros((0, 2))
        self.ends = np.concatenate(ends) if ends else np.zeros((0, 2))
        self.polygon = np.concatenate(owners) if owners else np.zeros(0, dtype=np.intp)
        side = self.ends - self.starts
        self.sides = side[:, 0].copy(), side[:, 1].copy()
        self.inverse_length2 = 1.0 / np.maximum((side * side).sum(axis=1), TINY)
        rperp = np.column_stack([side[:, 1], -side[:, 0]])
        self.normals = rperp * (1.0 / (np.sqrt((rperp * rperp).sum(axis=1)) + TINY))[:, None]
        self.offsets = (self.ends * self.normals).sum(axis=1)  # dot(v0, n)
        self.cross_min = self.normals[:, 0] * self.starts[:, 1] - self.normals[:, 1] * self.starts[:, 0]
        self.cross_max = self.normals[:, 0] * self.ends[:, 1] - self.normals[:, 1] * self.ends[:, 0]
        # Each polygon's edges are contiguous; ``first`` indexes the start of each run.
        starts_run: np.ndarray | list[bool] = (
            np.concatenate([[True], self.polygon[1:] != self.polygon[:-1]]) if len(self.polygon) else []
        )
        self.first = np.flatnonzero(starts_run)

    def distances(self, points: Points2D) -> np.ndarray:
        """``(N, E)`` distance from each of ``(N, 2)`` points to each edge segment [map units]."""
        side_x, side_y = self.sides
        rel_x = points[:, 0, None] - self.starts[:, 0]
        rel_y = points[:, 1, None] - self.starts[:, 1]
        along = np.clip((rel_x * side_x + rel_y * side_y) * self.inverse_length2, 0.0, 1.0)
        gap_x = rel_x - along * side_x
        gap_y = rel_y - along * side_y
        return np.sqrt(gap_x * gap_x + gap_y * gap_y)


class Lidar:
    """Rays of length ``sensing_range`` in ``rays`` evenly spaced directions.

    Args:
        space: the physics space; only obstacle shapes block rays. Obstacles must
            not be added after the lidar is built (the edges are read once).
        sensing_range: R_s [map units].
        rays: rays per robot per scan (>= 2*pi*R_s keeps neighbours one cell apart).
    """

    def __init__(self, space: pymunk.Space, sensing_range: float, rays: int) -> None:
        self.space = space
        self.sensing_range = sensing_range
        angles = np.arange(rays) * (2 * np.pi / rays)
        self.directions = np.column_stack([np.cos(angles), np.sin(angles)])
        self.reach = self.directions * sensing_range
        # Robots never block rays: the filter only lets obstacle shapes answer.
        self.filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY)
        self.edges = ObstacleEdges(space, OBSTACLE_CATEGORY)

    def _ends(self, positions: Points2D) -> tuple[np.ndarray, np.ndarray]:
        rays = len(self.directions)
        origins = np.repeat(positions, rays, axis=0)
        return origins, origins + np.tile(self.reach, (len(positions), 1))

    def scan_reference(self, positions: Points2D) -> Scan:
        """:meth:`scan` by one ``segment_query_first`` per ray: the definition of a hit."""
        positions = np.asarray(positions, dtype=float)
        origins, ends = self._ends(positions)
        fractions = np.ones(len(origins))
        query = self.space.segment_query_first
        shape_filter = self.filter
        for ray, (start, end) in enumerate(zip(origins.tolist(), ends.tolist(), strict=True)):
            info = query(start, end, 0.0, shape_filter)
            if info is not None:
                fractions[ray] = info.alpha
        return self._scan(origins, ends, fractions)

    @staticmethod
    def _scan(origins: np.ndarray, ends: np.ndarray, fractions: np.ndarray) -> Scan:
        hits = fractions < 1.0
        # origins + fractions[:, None] * (ends - origins), without the slow (R, 1) broadcast.
        endpoints = origins + np.repeat(fractions, 2).reshape(-1, 2) * (ends - origins)
        return Scan(origins=origins, endpoints=endpoints, hits=hits)

    def fractions(self, positions: Points2D, ends: np.ndarray) -> np.ndarray:
        """``(N * rays,)`` hit fraction of every ray (1 where nothing is hit)."""
        edges = self.edges
        count, rays = len(positions), len(self.directions)
        fractions = np.ones((count, rays))
        if count == 0 or len(edges.normals) == 0:
            return fractions.reshape(-1)
        # dot(a, n) - dot(v0, n): which side of each edge's line each robot stands on.
        origin_n = positions @ edges.normals.T  # (N, E)
        side = origin_n - edges.offsets
        near = edges.distances(positions) <= self.sensing_range + REACH_SLACK
        # A ray that starts inside (or on) a polygon hits it at alpha 0.
        # An (N, E) array reduced along axis 1 is an (N,) array (the stubs also allow a scalar).
        inside = np.asarray((np.maximum.reduceat(side, edges.first, axis=1) <= 0).any(axis=1))
        fractions[inside] = 0.0
        # Only edges facing the robot (d >= 0) can be entered.
        robot, edge = np.nonzero(near & (side >= 0) & ~inside[:, None])
        if len(robot) == 0:
            return fractions.reshape(-1)
        with np.errstate(over="ignore", invalid="ignore"):  # rays parallel to an edge: t = inf, no hit
            alpha = self._pair_alphas(positions, ends.reshape(count, rays, 2), robot, edge, origin_n, side)
        # Pairs come robot by robot (np.nonzero is row-major): reduce each robot's block.
        first = np.flatnonzero(np.concatenate([[True], robot[1:] != robot[:-1]]))
        fractions[robot[first]] = np.minimum(fractions[robot[first]], np.minimum.reduceat(alpha, first, axis=0))
        return fractions.reshape(-1)

    def _pair_alphas(self, positions: Points2D, ends: np.ndarray, robot: np.ndarray, edge: np.ndarray,
                     origin_n: np.ndarray, side: np.ndarray) -> np.ndarray:  # fmt: skip
        """``(P, R)`` Chipmunk's ``cpPolyShapeSegmentQuery`` for every (robot, edge) pair and ray; 1 for no hit."""
        edges = self.edges
        # x and y in separate (P, R) arrays: a trailing axis of 2 makes numpy ten times slower.
        end_x, end_y = ends[..., 0][robot], ends[..., 1][robot]
        normal_x, normal_y = edges.normals[edge, 0, None], edges.normals[edge, 1, None]
        bn = end_x * normal_x + end_y * normal_y
        alpha = side[robot, edge][:, None] / np.maximum(origin_n[robot, edge][:, None] - bn, TINY)
        # cpvlerp(a, b, t) = a (1 - t) + b t, then the point's position along the edge.
        rest = 1.0 - alpha
        point_x = positions[robot, 0, None] * rest + end_x * alpha
        point_y = positions[robot, 1, None] * rest + end_y * alpha
        along = normal_x * point_y - normal_y * point_x
        hit = (
            (alpha >= 0.0) & (alpha <= 1.0)
            & (edges.cross_min[edge][:, None] <= along) & (along <= edges.cross_max[edge][:, None])
        )  # fmt: skip
        return np.where(hit, alpha, 1.0)

    def scan(self, positions: Points2D) -> Scan:
        """One sweep from every ``(N, 2)`` position; rays are grouped robot by robot."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        origins, ends = self._ends(positions)
        return self._scan(origins, ends, self.fractions(positions, ends))
