"""Known obstacles as polygons: the occupied cells grown, joined, simplified and
inflated, the convex corners of the result (the roadmap's vertices) and the test of a line
tangent at a corner (the roadmap's edges); see ``planner.paths`` for why each step is there.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import shapely

from core.types import Points2D
from planner.tracing import cell_union

VERTEX_PUSH = 0.02
"""How far graph vertices sit outside the inflated outline [map units]."""

MITRE_LIMIT = 2.0
"""The roadmap's mitre limit: a square corner keeps its full mitre (a few vertices per wall)."""

BEVEL = 1.0
"""A mitre limit of 1: each corner is cut by the line tangent to the round buffer, so the outline
still contains every point within the inflation of a cell but reaches no farther than the round
buffer along a corner's bisector: it closes no diagonal gap between two wall ends that a round
footprint passes by more than the slack of its cut's ends (``planner/honest.py``)."""


def inflated_obstacles(
    occupied: npt.NDArray[np.bool_],
    inflation: float,
    tolerance: float,
    traced: bool = True,
    mitre_limit: float = MITRE_LIMIT,
) -> shapely.Geometry:
    """The occupied cells grown by ``inflation`` (mitre joins), as one geometry.

    ``traced``: the cells' union traced from the mask (``planner.tracing``) instead of
    GEOS's union of run boxes: the same point set, but its rings start elsewhere, so the
    simplified outline differs (``[planner] outline``). ``mitre_limit``: ``MITRE_LIMIT``, or
    ``BEVEL`` for the outline that closes no gap the round footprint passes.
    """
    if not occupied.any():
        return shapely.Polygon()
    # One cell of grid dilation joins scattered hits; it counts toward the inflation.
    grow = 1.0 if inflation >= 1.0 else 0.0
    if grow:
        occupied = _grown_by_one(occupied)
    cells = cell_union(occupied) if traced else shapely.union_all(_run_boxes(occupied))
    if tolerance > 0:
        cells = shapely.simplify(cells, tolerance)
    distance = inflation - grow + tolerance
    if distance <= 0:
        return cells
    return shapely.buffer(cells, distance, join_style="mitre", mitre_limit=mitre_limit)


def _grown_by_one(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """``(H, W)`` True where a cell or one of its 8 neighbours is True.

    ``scipy.ndimage.binary_dilation`` with a 3 x 3 square, as two passes of three
    shifted ORs: the same cells, about 15 times faster on a 512 x 512 map (every
    roadmap build grows the whole map).
    """
    padded = np.zeros((mask.shape[0] + 2, mask.shape[1] + 2), dtype=bool)
    padded[1:-1, 1:-1] = mask
    across = padded[:, :-2] | padded[:, 1:-1] | padded[:, 2:]
    return across[:-2] | across[1:-1] | across[2:]


def _run_boxes(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.object_]:
    """Boxes covering ``mask``: horizontal runs, stacked where rows repeat the same run.

    A wall seen by a lidar is a band of identical runs; stacking them first makes
    the union that follows an order of magnitude cheaper.
    """
    padded = np.pad(mask, ((0, 0), (1, 1))).astype(np.int8)
    change = np.diff(padded, axis=1)
    # one flat scan for both edges (a 2-D nonzero is slow); row-major order pairs each end with its start
    edges = np.flatnonzero(change)
    kind = change.ravel()[edges]
    rows, starts = np.divmod(edges[kind == 1], change.shape[1])
    ends = edges[kind == -1] % change.shape[1]
    order = np.lexsort((rows, ends, starts))
    rows, starts, ends = rows[order], starts[order], ends[order]
    new_box = np.ones(len(rows), dtype=bool)
    new_box[1:] = (starts[1:] != starts[:-1]) | (ends[1:] != ends[:-1]) | (rows[1:] != rows[:-1] + 1)
    first = np.flatnonzero(new_box)
    last = np.append(first[1:], len(rows)) - 1
    return shapely.box(starts[first], rows[first], ends[first], rows[last] + 1)


def convex_corners(parts: npt.NDArray[np.object_]) -> tuple[Points2D, npt.NDArray[np.float64]]:
    """Convex corners of the obstacle pieces, pushed outward, with their ring neighbours.

    Each ring of an oriented polygon has the obstacle on its left, so a left turn is a
    convex corner of the obstacle (a reflex one of free space).
    """
    if len(parts) == 0:
        return np.empty((0, 2)), np.empty((0, 2, 2))
    rings = np.concatenate([shapely.get_exterior_ring(parts), *(_interiors(parts))])
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    starts = np.searchsorted(ring_of, np.arange(len(rings)))
    sizes = np.append(starts[1:], len(coords)) - starts - 1  # without the closing repeat
    # every ring at once, in ring order: each vertex with its previous and next on its ring
    sizes = np.where(sizes >= 3, sizes, 0)
    ring = np.repeat(np.arange(len(rings)), sizes)
    if len(ring) == 0:
        return np.empty((0, 2)), np.empty((0, 2, 2))
    first = starts[ring]
    position = np.arange(len(ring)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    size = sizes[ring]
    here = coords[first + position]
    previous = coords[first + (position - 1) % size]
    following = coords[first + (position + 1) % size]
    incoming, outgoing = here - previous, following - here
    turn = incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0]
    convex = turn > 1e-9
    unit_in = incoming / np.linalg.norm(incoming, axis=1, keepdims=True)
    unit_out = outgoing / np.linalg.norm(outgoing, axis=1, keepdims=True)
    # Outward normals are the right-hand normals of edges that have the obstacle on the left.
    outward = np.stack([unit_in[:, 1] + unit_out[:, 1], -(unit_in[:, 0] + unit_out[:, 0])], axis=1)
    outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
    return here[convex] + VERTEX_PUSH * outward[convex], np.stack([previous[convex], following[convex]], axis=1)


def tangent_at(
    vertex: npt.NDArray[np.float64], other: npt.NDArray[np.float64], neighbours: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """True where the line vertex -> other leaves both ring neighbours on one side: tangent at a
    convex corner of :func:`convex_corners` (its ``neighbours``), so a shortest path may bend there.

    Broadcasts; ``neighbours`` has shape ``(..., 2, 2)`` (previous, next).
    """
    direction = other - vertex
    to_neighbour = neighbours - vertex[..., None, :]
    side = direction[..., None, 0] * to_neighbour[..., 1] - direction[..., None, 1] * to_neighbour[..., 0]
    return side[..., 0] * side[..., 1] >= -1e-9


def tangent_planes(dx: np.ndarray, dy: np.ndarray, to_neighbour: np.ndarray) -> npt.NDArray[np.bool_]:
    """:func:`tangent_at` for directions ``(dx, dy)`` = other - vertex, ``(Q, V)`` each, and
    ``(V, 2, 2)`` neighbour - vertex (previous, next): the same float operations."""
    previous = dx * to_neighbour[:, 0, 1] - dy * to_neighbour[:, 0, 0]
    following = dx * to_neighbour[:, 1, 1] - dy * to_neighbour[:, 1, 0]
    return previous * following >= -1e-9


def _interiors(parts: npt.NDArray[np.object_]) -> list[npt.NDArray[np.object_]]:
    counts = shapely.get_num_interior_rings(parts)
    return [shapely.get_interior_ring(parts[counts > k], k) for k in range(int(counts.max(initial=0)))]
