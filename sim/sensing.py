"""A 360-degree lidar built on pymunk segment queries.

pymunk has no batch ray query, so each ray is one ``segment_query_first`` call
(about 450k rays/s here); everything after the query is numpy.
"""

from __future__ import annotations

import numpy as np
import pymunk

from planner.types import Points2D, Scan
from sim.physics import OBSTACLE_CATEGORY


class Lidar:
    """Rays of length ``sensing_range`` in ``rays`` evenly spaced directions.

    Args:
        space: the physics space; only obstacle shapes block rays.
        sensing_range: R_s [map units].
        rays: rays per robot per scan (>= 2*pi*R_s keeps neighbours one cell apart).
    """

    def __init__(self, space: pymunk.Space, sensing_range: float, rays: int) -> None:
        self.space = space
        self.sensing_range = sensing_range
        angles = np.arange(rays) * (2 * np.pi / rays)
        self.directions = np.column_stack([np.cos(angles), np.sin(angles)])
        # Robots never block rays: the filter only lets obstacle shapes answer.
        self.filter = pymunk.ShapeFilter(mask=OBSTACLE_CATEGORY)

    def scan(self, positions: Points2D) -> Scan:
        """One sweep from every ``(N, 2)`` position; rays are grouped robot by robot."""
        positions = np.asarray(positions, dtype=float)
        rays = len(self.directions)
        origins = np.repeat(positions, rays, axis=0)
        ends = origins + np.tile(self.directions * self.sensing_range, (len(positions), 1))
        fractions = np.ones(len(origins))
        query = self.space.segment_query_first
        shape_filter = self.filter
        for ray, (start, end) in enumerate(zip(origins.tolist(), ends.tolist(), strict=True)):
            info = query(start, end, 0.0, shape_filter)
            if info is not None:
                fractions[ray] = info.alpha
        hits = fractions < 1.0
        endpoints = origins + fractions[:, None] * (ends - origins)
        return Scan(origins=origins, endpoints=endpoints, hits=hits)
