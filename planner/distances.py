"""Shortest-path distances on a roadmap from a few sources to many targets (Dijkstra from
every source at once; see ``planner.paths`` for the roadmap)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from core.types import Point2D, Points2D

SHALLOW = 0.25
"""A source at most this deep inside an inflated obstacle (tracking error: a robot that halted
next to a wall, a wall seen once it stood there) may leave along its way [map units]."""

if TYPE_CHECKING:  # paths imports this module
    from planner.paths import Roadmap


class SourceDistances:
    """Shortest-path distances from a few sources to the graph, for many targets."""

    def __init__(self, roadmap: Roadmap, sources: Points2D) -> None:
        self.roadmap = roadmap
        self.sources = sources
        self._launch = roadmap.escape(sources)  # where each source's planning starts
        self._escape_length = np.linalg.norm(self._launch - sources, axis=1)
        vertex_count = len(roadmap.vertices)
        visible = roadmap._visible_vertices(self._launch)
        rows, cols = np.nonzero(visible)
        lengths = self._escape_length[rows] + np.linalg.norm(self._launch[rows] - roadmap.vertices[cols], axis=1)
        graph = roadmap.graph.tocoo()
        # Source nodes only have outgoing edges, so no path passes through a source
        # (a source inside an obstacle would otherwise be a shortcut through it).
        size = vertex_count + len(sources)
        full = csr_matrix(
            (
                np.concatenate([graph.data, lengths]),
                (np.concatenate([graph.row, vertex_count + rows]), np.concatenate([graph.col, cols])),
            ),
            shape=(size, size),
        )
        self._distance, self._predecessor = dijkstra(
            full, directed=True, indices=np.arange(vertex_count, size), return_predecessors=True
        )
        self._vertex_count = vertex_count
        self._routes: dict[tuple[int, int], Points2D] = {}  # (source, last vertex) -> path without the target
        self._eroded: dict[int, shapely.Geometry] = {}  # source -> its piece, less what is no deeper

    def to(self, source: int, targets: Points2D) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.intp]]:
        """Shortest distance from ``sources[source]`` to each target.

        Returns:
            ``(M,)`` distances (inf if unreachable) [map units] and ``(M,)`` the last
            graph vertex before each target (-1 for the straight segment), for ``path``.
        """
        distance, via = self.to_all(np.asarray(targets, dtype=np.float64).reshape(-1, 2), [source])
        return distance[0], via[0]

    def to_all(
        self, targets: Points2D, sources: list[int] | None = None
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.intp]]:
        """``(S, M)`` distances and last vertices from the chosen sources (all by default)."""
        roadmap = self.roadmap
        chosen = np.arange(len(self.sources)) if sources is None else np.asarray(sources, dtype=np.intp)
        targets = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
        count = len(targets)
        pair_source = np.repeat(chosen, count)
        pair_target = np.tile(np.arange(count), len(chosen))
        starts = self._launch[pair_source]
        direct = roadmap.segments_clear(starts, targets[pair_target])
        straight = self._escape_length[pair_source] + np.linalg.norm(targets[pair_target] - starts, axis=1)
        distance = np.where(direct, straight, np.inf)
        distance = distance.reshape(len(chosen), count)
        via = np.full((len(chosen), count), -1, dtype=np.intp)
        blocked = ~direct.reshape(len(chosen), count)
        need = np.nonzero(blocked.any(axis=0))[0]
        if len(need) and self._vertex_count:
            to_vertex = self._distance[chosen][:, : self._vertex_count]  # (S, V)
            best_total, best = roadmap._last_vertices(targets[need], to_vertex)  # (S, Q) each
            sub_blocked = blocked[:, need]
            distance[:, need] = np.where(sub_blocked, best_total, distance[:, need])
            via[:, need] = np.where(sub_blocked & np.isfinite(best_total), best, -1)
        return distance, via

    def path(self, source: int, target: Point2D, via: int) -> Points2D:
        """``(K, 2)`` polyline from ``sources[source]`` to ``target`` ending through ``via``."""
        target = np.asarray(target, dtype=np.float64)
        key = (source, int(via))
        route = self._routes.get(key)
        if route is None:  # the DFS asks for many targets through the same last vertex
            start = self.sources[source]
            head = [start] if self._escape_length[source] == 0 else [start, self._launch[source]]
            chain = []
            node = int(via)
            predecessor = self._predecessor[source]
            while 0 <= node < self._vertex_count:
                chain.append(self.roadmap.vertices[node])
                node = int(predecessor[node])
            route = np.array([*head, *chain[::-1]])
            keep = np.ones(len(route), dtype=bool)
            keep[1:] = np.any(route[1:] != route[:-1], axis=1)
            route = self._routes[key] = route[keep]
        last = route[-1]
        if target[0] == last[0] and target[1] == last[1]:  # a robot that stays has a one-row path
            points = route.copy()
        else:
            points = np.empty((len(route) + 1, 2))
            points[:-1], points[-1] = route, target
        # a shallow start heads for its next corner at once (``_leaves_along``)
        if self._escape_length[source] > 0 and len(points) >= 3 and self._leaves_along(source, points[2]):
            return np.delete(points, 1, axis=0)
        return points

    def _leaves_along(self, source: int, point: Point2D) -> bool:
        """Whether the robot at ``sources[source]``, shallowly inside one inflated obstacle, may head
        straight for ``point`` instead of first stepping out by the shortest way (``Roadmap.escape``).

        True when it stands at most ``SHALLOW`` deep in exactly one piece, and the segment to
        ``point`` gets no deeper than it stands (it misses that piece eroded by the depth: the
        points deeper than that) and misses every other piece. So the robot is never nearer the
        obstacle than where it stands. Why: the shortest way out is fixed by the wall, not by where
        the robot goes; it may point away from a robot it is linked to, and a link that stands
        beyond the transit range (tracking error) may not grow at all, so every move of such a
        pair would be cut at its start (issue #11, the seventh session's diagnosis of dense 9204).
        """
        roadmap = self.roadmap
        if self._escape_length[source] > 2 * SHALLOW:  # the escape is the depth and a push past it
            return False
        start = self.sources[source]
        parts = roadmap._part_tree.query(shapely.points(start), predicate="intersects")
        if len(parts) != 1:
            return False
        depth = float(shapely.distance(shapely.boundary(roadmap._parts[int(parts[0])]), shapely.points(start)))
        if depth > SHALLOW:
            return False
        line = shapely.linestrings([start, point])
        hits = roadmap._part_tree.query(line, predicate="intersects")
        if any(int(part) != int(parts[0]) for part in hits):
            return False
        eroded = self._eroded.get(source)
        if eroded is None:
            eroded = self._eroded[source] = shapely.buffer(roadmap._parts[int(parts[0])], -(max(depth, 0.0) + 1e-3))
        return not bool(shapely.intersects(eroded, line))
