"""Shortest obstacle-avoiding paths on the known map (paper section III: Dijkstra
over a visibility graph).

Only known OCCUPIED cells are obstacles; unknown space is optimistic (free). The
roadmap is rebuilt from the belief every planning iteration (steps 1 and 2 and the
corners and the tangent test of step 3 are in ``planner.outline``):

1. the occupied cells are dilated by one cell on the grid, which joins a lidar's
   thin, scattered hits into solid walls;
2. the cells become polygons (one box per horizontal run, unioned), simplified by
   ``simplify_tolerance`` and then inflated with mitre joins. Simplifying may cut
   into a polygon by at most the tolerance, so the buffer distance is grown by it:
   the result still covers every point closer than ``inflation`` to an occupied
   cell. Mitre joins keep a wall a handful of vertices, unlike round ones;
3. the visibility graph's vertices are the convex corners of the inflated
   obstacles (a shortest path only bends there), pushed out by ``outline.VERTEX_PUSH`` so
   that a path touching a corner does not count as entering it. Only bitangent
   edges are kept (the line is tangent to the obstacle at both ends); edges are
   tested in one batch against the obstacles' prepared geometry.

Dijkstra runs in ``scipy.sparse.csgraph`` (``planner.distances``). A source standing inside an inflated
obstacle (a robot pushed close to a wall, or a wall seen only once the robot stood
next to it) first leaves it by the shortest way out, then plans from there; it may
not cut through the obstacle it stands in. Only a source at most ``distances.SHALLOW`` deep
(tracking error) may instead head straight for its path's next corner, when that leg gets no
deeper than it stands (``SourceDistances._leaves_along``; issue #11).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import repeat
from typing import cast

import numpy as np
import numpy.typing as npt
import shapely
from scipy.sparse import csr_matrix

from core.types import Points2D
from planner.belief import OCCUPIED, BeliefMap
from planner.distances import SourceDistances
from planner.outline import (
    BEVEL,
    MITRE_LIMIT,
    VERTEX_PUSH,
    convex_corners,
    inflated_obstacles,
    tangent_at,
    tangent_planes,
)

__all__ = [
    "ESCAPE_PUSH",
    "REMEMBERED",
    "Roadmap",
    "RoadmapCache",
    "SourceDistances",
    "build_roadmap",
]

ESCAPE_PUSH = 0.05
"""How far past the inflated outline a source inside it starts planning [map units]."""

NEAR = 2 * VERTEX_PUSH
"""A point outside an inflated obstacle but nearer its outline than this plans from ``ESCAPE_PUSH``
outside it (``Roadmap.escape``): past the strip where no graph vertex is tangent [map units]."""

_NO_PART = -1

REMEMBERED = 200_000
"""Most answers a roadmap keeps of each kind (segments, vertex visibility rows); a full
store is emptied, which costs only recomputation. About 30 MB of segments."""


@dataclass(frozen=True)
class Roadmap:
    """Inflated known obstacles and their reduced visibility graph.

    Attributes:
        width: map width W [map units].
        height: map height H [map units].
        border: robot centres stay this far inside the map's edge [map units].
        obstacles: the inflated obstacles as one (Multi)Polygon, possibly empty.
        vertices: ``(V, 2)`` graph vertices [map units].
        graph: ``(V, V)`` sparse edge lengths, symmetric [map units].
    """

    width: float
    height: float
    border: float
    obstacles: shapely.Geometry
    vertices: Points2D
    graph: csr_matrix
    _parts: npt.NDArray[np.object_]
    _part_tree: shapely.STRtree
    _neighbours: npt.NDArray[np.float64]  # (V, 2, 2) ring neighbours of each vertex
    # Answers already computed on this roadmap, which a planning call asks for again and
    # again (the same candidates for other parents, fallback rings, other start robots)
    # and which the next iterations reuse while the known obstacles stay the same.
    _clear: dict[bytes, bool] = field(default_factory=dict, repr=False, compare=False)
    _visible: dict[bytes, npt.NDArray[np.bool_]] = field(default_factory=dict, repr=False, compare=False)

    # ---- point and segment tests ----

    def in_map(self, points: Points2D) -> npt.NDArray[np.bool_]:
        """``(M,)`` True where a robot centred there stays ``border`` inside the map."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return (
            (points[:, 0] >= self.border)
            & (points[:, 0] <= self.width - self.border)
            & (points[:, 1] >= self.border)
            & (points[:, 1] <= self.height - self.border)
        )

    def part_containing(self, points: Points2D) -> npt.NDArray[np.intp]:
        """``(M,)`` index of the inflated obstacle piece holding each point, or -1."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        result = np.full(len(points), _NO_PART, dtype=np.intp)
        if len(points) == 0 or len(self._parts) == 0:
            return result
        which, part = self._part_tree.query(shapely.points(points), predicate="intersects")
        result[which] = part
        return result

    def is_clear(self, points: Points2D) -> npt.NDArray[np.bool_]:
        """``(M,)`` True where a point is inside the map and outside every inflated obstacle."""
        return self.in_map(points) & (self.part_containing(points) == _NO_PART)

    def escape(self, points: Points2D) -> Points2D:
        """``(M, 2)``: each point, or for one inside an inflated obstacle the nearest point just outside
        it, or for one outside but nearer the outline than ``NEAR`` that the strip cuts off
        (``_strip_cut``), that point pushed out to ``ESCAPE_PUSH``.

        Why the near ones too: the graph's vertices sit ``VERTEX_PUSH`` outside the outline, and a
        point in the thin strip between an edge and the lines from each of the edge's corner vertices
        to the edge's far end fails the tangent test at both corners (the line to either corner,
        extended back past the point, enters the obstacle), so it sees neither: its paths come out
        infinite or round the far side. A robot gets there by tracking error off a trail that runs
        along the edge (issue #11, soak 11's maze 3712: the convoy step ended robot 5 0.006 outside
        the outline, its paths to both neighbours were infinite, the rewind undid the step and the
        convoy repeated it for 125 iterations). The push is outward, away from the nearest outline
        point, so the launch leg is clear of the obstacle. A near point the strip does not cut off (one
        on a trail between two vertices sees both) keeps its paths: pushing every near point lengthened
        every path along an edge by the two launch legs, which may lift a gap set at the transit range
        past it. One that fails the test at only one corner is cut off too: it planned round the far
        corner, a detour of twice the edge.
        """
        points = np.array(points, dtype=np.float64).reshape(-1, 2)
        part = self.part_containing(points)
        outside = np.flatnonzero(part == _NO_PART)
        near = outside[:0]
        if len(outside) and len(self._parts):
            gap = shapely.distance(self.obstacles, shapely.points(points[outside]))
            near = outside[gap < NEAR]
            if len(near):
                lines = shapely.shortest_line(self.obstacles, shapely.points(points[near]))
                nearest = shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 0]
                outward = points[near] - nearest
                outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
                pushed = nearest + ESCAPE_PUSH * outward
                cut = self._strip_cut(points[near], pushed)  # only those: the rest keep their paths
                near = near[cut]
                points[near] = pushed[cut]
        inside = np.flatnonzero(part != _NO_PART)
        if len(inside) == 0 and not len(near):
            return points
        lines = shapely.shortest_line(shapely.boundary(self._parts[part[inside]]), shapely.points(points[inside]))
        nearest = shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 0]
        outward = nearest - points[inside]
        outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
        points[inside] = nearest + ESCAPE_PUSH * outward
        # Past a concave corner, or into a neighbouring piece, that push can stay inside:
        # those few points go to the nearest point of the whole outline grown by the push.
        moved = np.concatenate([inside, near])
        trapped = moved[self.part_containing(points[moved]) != _NO_PART]
        if len(trapped):
            grown = shapely.boundary(shapely.buffer(self.obstacles, 2 * ESCAPE_PUSH))
            lines = shapely.shortest_line(grown, shapely.points(points[trapped]))
            points[trapped] = shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 0]
        return points

    def _strip_cut(self, points: Points2D, pushed: Points2D) -> npt.NDArray[np.bool_]:
        """``(M,)`` for points just outside the outline and the same ``pushed`` out: True where the point
        sees no graph vertex, or where a vertex in plain sight of it (a clear segment) fails the tangent
        test from it but passes from ``pushed``: the strip, not the walls, hides that vertex."""
        if len(self.vertices) == 0:
            return np.zeros(len(points), dtype=bool)
        seen = self._visible_vertices(points)
        cut: npt.NDArray[np.bool_] = np.asarray(~seen.any(axis=1), dtype=bool)
        rows, cols = np.nonzero(self._visible_vertices(pushed) & ~seen & ~cut[:, None])
        if len(rows):
            clear = self._segments_miss(points[rows], self.vertices[cols])
            cut[rows[clear]] = True
        return cut

    def segments_clear(self, starts: Points2D, ends: Points2D) -> npt.NDArray[np.bool_]:
        """``(E,)`` True where the segment ``starts[i] -> ends[i]`` misses every inflated obstacle.

        Args:
            starts: ``(E, 2)`` segment starts [map units].
            ends: ``(E, 2)`` segment ends [map units].
        """
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        ends = np.asarray(ends, dtype=np.float64).reshape(-1, 2)
        if len(starts) == 0 or len(self._parts) == 0:
            return np.ones(len(starts), dtype=bool)
        keys = _row_keys(np.concatenate([starts, ends], axis=1))
        cache = self._clear
        if len(cache) > REMEMBERED:
            cache.clear()
        known = np.array(list(map(cache.get, keys, repeat(-1))), dtype=np.int8)  # map: no Python loop
        todo = np.flatnonzero(known < 0)
        if len(todo):
            answer = self._segments_miss(starts[todo], ends[todo])
            known[todo] = answer
            cache.update(zip([keys[i] for i in todo.tolist()], answer.tolist(), strict=True))
        return known.astype(bool)

    def _segments_miss(self, starts: Points2D, ends: Points2D) -> npt.NDArray[np.bool_]:
        """:meth:`segments_clear` without the remembered answers, for ``(E, 2)`` arrays, E >= 1."""
        # GEOS refuses a zero-length line; a segment to itself becomes a tiny one.
        same = np.all(starts == ends, axis=1)
        ends = np.where(same[:, None], starts + np.array([1e-9, 0.0]), ends)
        lines = shapely.linestrings(np.stack([starts, ends], axis=1))
        # ``lines`` is an array, so this is one bool per segment (the stubs also allow a scalar).
        return ~np.asarray(shapely.intersects(self.obstacles, lines), dtype=bool)

    # ---- shortest paths ----

    def distances_from(self, sources: Points2D) -> SourceDistances:
        """Dijkstra from every source at once; query it with ``SourceDistances.to``."""
        return SourceDistances(self, np.asarray(sources, dtype=np.float64).reshape(-1, 2))

    def _visible_vertices(self, points: Points2D) -> npt.NDArray[np.bool_]:
        """``(P, V)`` True where the segment point -> vertex is clear and tangent at the vertex."""
        count, vertex_count = len(points), len(self.vertices)
        if vertex_count == 0 or count == 0:
            return np.zeros((count, vertex_count), dtype=bool)
        keys = _row_keys(points)
        if len(self._visible) * vertex_count > 8 * REMEMBERED:  # rows of V bools
            self._visible.clear()
        todo = [i for i, key in enumerate(keys) if key not in self._visible]
        if todo:
            fresh = points[todo]
            tangent = tangent_at(self.vertices[None, :, :], fresh[:, None, :], self._neighbours[None])
            rows, cols = np.nonzero(tangent)
            clear = self._segments_miss(fresh[rows], self.vertices[cols]) if len(rows) else np.ones(0, dtype=bool)
            visible = np.zeros((len(todo), vertex_count), dtype=bool)
            visible[rows[clear], cols[clear]] = True
            self._visible.update(zip([keys[i] for i in todo], visible, strict=True))
        return np.stack([self._visible[key] for key in keys])

    def _last_vertices(
        self, points: Points2D, to_vertex: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.intp]]:
        """``(S, Q)`` least ``to_vertex[s, v] + |points[q] - v|`` over the vertices v visible
        from ``points[q]`` (inf if none), and the ``(S, Q)`` vertex that gives it.

        Equal to the minimum over the full ``_visible_vertices`` matrix, ties to the lowest
        vertex index, but lazy: each pair's vertices are tried in ascending order of that
        sum, in chunks that double, and the first visible one is the answer. A few
        segment tests per point instead of one for every tangent vertex.
        """
        sources, count = len(to_vertex), len(points)
        # x and y apart, with tangent_at's and the norm's float operations (fast on numpy's inner loops)
        dx = points[:, 0, None] - self.vertices[None, :, 0]  # (Q, V)
        dy = points[:, 1, None] - self.vertices[None, :, 1]
        tangent = tangent_planes(dx, dy, self._neighbours - self.vertices[:, None, :])  # (Q, V)
        leg = np.sqrt(dx * dx + dy * dy)
        total = to_vertex[:, None, :] + np.where(tangent, leg, np.inf)[None]  # (S, Q, V)
        total = total.reshape(sources * count, -1)
        order = np.argsort(total, axis=1, kind="stable")
        best_total = np.full(sources * count, np.inf)
        best = np.zeros(sources * count, dtype=np.intp)
        point_of = np.tile(np.arange(count), sources)
        pending, rank, chunk = np.arange(sources * count), 0, 8
        while len(pending) and rank < total.shape[1]:
            columns = order[pending, rank : rank + chunk]
            sums = np.take_along_axis(total[pending], columns, axis=1)
            rows, slots = np.nonzero(np.isfinite(sums))
            clear = self.segments_clear(points[point_of[pending[rows]]], self.vertices[columns[rows, slots]])
            hit = np.zeros(columns.shape, dtype=bool)
            hit[rows[clear], slots[clear]] = True
            found = hit.any(axis=1)
            first = hit.argmax(axis=1)[found]
            best[pending[found]] = columns[found, first]
            best_total[pending[found]] = sums[found, first]
            # sorted ascending: after an inf every later sum is inf too
            pending = pending[~found & np.isfinite(sums).all(axis=1)]
            rank, chunk = rank + chunk, 2 * chunk
        return best_total.reshape(sources, count), best.reshape(sources, count)


def _row_keys(rows: npt.NDArray[np.float64]) -> list[bytes]:
    """One ``bytes`` key per row of a float array: its exact bit pattern."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    # numpy types tolist() of a void array as a scalar; it is one bytes object per row.
    return cast(list[bytes], rows.view(np.dtype((np.void, rows.shape[1] * 8))).ravel().tolist())


def build_roadmap(
    belief: BeliefMap,
    inflation: float,
    border: float,
    simplify_tolerance: float = 1.0,
    traced: bool = True,
    mitre_limit: float = MITRE_LIMIT,
) -> Roadmap:
    """Inflate the belief's known obstacles and build their visibility graph.

    Args:
        belief: the pack's map.
        inflation: robot radius + clearance: how far robot centres keep from any
            occupied cell [map units].
        border: how far robot centres keep from the map's edge [map units].
        simplify_tolerance: outline simplification before inflation [map units].
        traced: trace the cells' outline (the default) instead of unioning them (``[planner] outline``).
        mitre_limit: the inflation's corners (``planner.outline.MITRE_LIMIT`` or ``BEVEL``).
    """
    height, width = belief.cells.shape
    occupied = belief.cells == OCCUPIED
    obstacles = inflated_obstacles(occupied, inflation, simplify_tolerance, traced, mitre_limit)
    parts = np.asarray(shapely.get_parts(obstacles))
    parts = shapely.orient_polygons(parts, exterior_cw=False) if len(parts) else parts
    shapely.prepare(obstacles)
    vertices, neighbours = convex_corners(parts)
    roadmap = Roadmap(
        width=float(width),
        height=float(height),
        border=float(border),
        obstacles=obstacles,
        vertices=np.empty((0, 2)),
        graph=csr_matrix((0, 0)),
        _parts=parts,
        _part_tree=shapely.STRtree(parts),
        _neighbours=np.empty((0, 2, 2)),
    )
    keep = roadmap.in_map(vertices) & (roadmap.part_containing(vertices) == _NO_PART)
    vertices, neighbours = vertices[keep], neighbours[keep]
    # (V, V): tangent at column i toward row j (``tangent_planes``' layout); an edge needs
    # both ends, i < j, row-major
    dx = vertices[:, 0, None] - vertices[None, :, 0]
    dy = vertices[:, 1, None] - vertices[None, :, 1]
    tangent = tangent_planes(dx, dy, neighbours - vertices[:, None, :])
    first, second = np.nonzero(np.triu(tangent & tangent.T, k=1))
    clear = roadmap._segments_miss(vertices[first], vertices[second]) if len(first) else np.ones(0, dtype=bool)
    first, second = first[clear], second[clear]
    lengths = np.linalg.norm(vertices[first] - vertices[second], axis=1)
    size = len(vertices)
    graph = csr_matrix(
        (np.concatenate([lengths, lengths]), (np.concatenate([first, second]), np.concatenate([second, first]))),
        shape=(size, size),
    )
    return Roadmap(
        width=roadmap.width,
        height=roadmap.height,
        border=roadmap.border,
        obstacles=obstacles,
        vertices=vertices,
        graph=graph,
        _parts=parts,
        _part_tree=roadmap._part_tree,
        _neighbours=neighbours,
    )


class RoadmapCache:
    """The roadmap of a belief's known obstacles, rebuilt only when the OCCUPIED cells change.

    Args:
        inflation: robot radius + clearance [map units].
        border: how far from the map's edge robots keep [map units].
        simplify_tolerance: see :func:`build_roadmap` [map units].
        traced: see :func:`build_roadmap`.

    Attributes:
        mitre_limit: the outline's corners; ``bevel`` switches to ``BEVEL`` for good (``planner/honest.py``).
    """

    def __init__(self, inflation: float, border: float, simplify_tolerance: float, traced: bool = True) -> None:
        self.inflation = inflation
        self.border = border
        self.simplify_tolerance = simplify_tolerance
        self.traced = traced
        self.mitre_limit = MITRE_LIMIT
        self._key: bytes | None = None
        self._roadmap: Roadmap | None = None

    def __call__(self, belief: BeliefMap) -> Roadmap:
        """The roadmap for ``belief``."""
        key = bytes(str(belief.cells.shape), "ascii") + np.packbits(belief.cells == OCCUPIED).tobytes()
        if self._roadmap is None or key != self._key:
            self._roadmap = self.build(belief, self.mitre_limit)
            self._key = key
        return self._roadmap

    def build(self, belief: BeliefMap, mitre_limit: float) -> Roadmap:
        """A fresh roadmap of ``belief`` with this cache's settings and ``mitre_limit``."""
        return build_roadmap(belief, self.inflation, self.border, self.simplify_tolerance, self.traced, mitre_limit)

    def bevel(self) -> None:
        """Build every later roadmap with ``BEVEL`` corners."""
        self.mitre_limit, self._roadmap = BEVEL, None
