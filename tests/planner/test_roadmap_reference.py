"""The roadmap build's fast paths against the plain implementations they replaced (issue 14).

Each reference below is the earlier, obviously-right code; on random worlds of boxes and
scattered lidar-like hits the fast build must give the same obstacles, vertices, ring
neighbours and graph, bit for bit (any difference would change a run's result).
"""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix

from planner.belief import OCCUPIED, BeliefMap
from planner.outline import VERTEX_PUSH, _grown_by_one, _interiors, _run_boxes, convex_corners, tangent_at
from planner.paths import Roadmap, SourceDistances, build_roadmap
from tests.planner.worlds import random_boxes


def reference_run_boxes(mask: np.ndarray) -> np.ndarray:
    padded = np.pad(mask, ((0, 0), (1, 1))).astype(np.int8)
    change = np.diff(padded, axis=1)
    rows, starts = np.nonzero(change == 1)
    _, ends = np.nonzero(change == -1)
    order = np.lexsort((rows, ends, starts))
    rows, starts, ends = rows[order], starts[order], ends[order]
    new_box = np.ones(len(rows), dtype=bool)
    new_box[1:] = (starts[1:] != starts[:-1]) | (ends[1:] != ends[:-1]) | (rows[1:] != rows[:-1] + 1)
    first = np.flatnonzero(new_box)
    last = np.append(first[1:], len(rows)) - 1
    return shapely.box(starts[first], rows[first], ends[first], rows[last] + 1)


def reference_convex_corners(parts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if len(parts) == 0:
        return np.empty((0, 2)), np.empty((0, 2, 2))
    rings = np.concatenate([shapely.get_exterior_ring(parts), *(_interiors(parts))])
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    corners, neighbour_list = [], []
    starts = np.searchsorted(ring_of, np.arange(len(rings)))
    ends = np.append(starts[1:], len(coords))
    for start, end in zip(starts, ends, strict=True):
        ring = coords[start : end - 1]
        if len(ring) < 3:
            continue
        previous, following = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        incoming, outgoing = ring - previous, following - ring
        turn = incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0]
        convex = turn > 1e-9
        unit_in = incoming / np.linalg.norm(incoming, axis=1, keepdims=True)
        unit_out = outgoing / np.linalg.norm(outgoing, axis=1, keepdims=True)
        outward = np.stack([unit_in[:, 1] + unit_out[:, 1], -(unit_in[:, 0] + unit_out[:, 0])], axis=1)
        outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-12)
        corners.append(ring[convex] + VERTEX_PUSH * outward[convex])
        neighbour_list.append(np.stack([previous[convex], following[convex]], axis=1))
    if not corners:
        return np.empty((0, 2)), np.empty((0, 2, 2))
    return np.concatenate(corners), np.concatenate(neighbour_list)


def reference_graph(roadmap: Roadmap) -> csr_matrix:
    """The bitangent graph of ``roadmap``'s vertices, every pair tested against the whole obstacle."""
    vertices, neighbours = roadmap.vertices, roadmap._neighbours
    tangent = tangent_at(vertices[:, None, :], vertices[None, :, :], neighbours[:, None])
    first, second = np.nonzero(np.triu(tangent & tangent.T, k=1))
    if len(first):
        lines = shapely.linestrings(np.stack([vertices[first], vertices[second]], axis=1))
        clear = ~np.asarray(shapely.intersects(roadmap.obstacles, lines), dtype=bool)
        first, second = first[clear], second[clear]
    lengths = np.linalg.norm(vertices[first] - vertices[second], axis=1)
    size = len(vertices)
    return csr_matrix(
        (np.concatenate([lengths, lengths]), (np.concatenate([first, second]), np.concatenate([second, first]))),
        shape=(size, size),
    )


def lidar_like(seed: int, size: int, boxes: int, hits: float) -> np.ndarray:
    """Boxes, their outlines only partly seen, plus scattered single hits: what a run's belief holds."""
    rng = np.random.default_rng(seed)
    solid = random_boxes(rng, size, size, boxes, size=size // 3)
    outline = solid & ~np.pad(solid, 1)[2:, 1:-1] | solid & ~np.pad(solid, 1)[:-2, 1:-1]
    outline |= solid & ~np.pad(solid, 1)[1:-1, 2:] | solid & ~np.pad(solid, 1)[1:-1, :-2]
    seen = outline & (rng.random(outline.shape) < 0.7)
    return seen | (rng.random(outline.shape) < hits)


worlds = st.tuples(st.integers(0, 2**32 - 1), st.integers(1, 6), st.floats(0.0, 0.01))


@settings(max_examples=40, deadline=None)
@given(worlds)
def test_run_boxes_and_corners_equal_the_references(world) -> None:
    occupied = _grown_by_one(lidar_like(*world[:1], 96, *world[1:]))
    if not occupied.any():
        return
    assert list(shapely.to_wkb(_run_boxes(occupied))) == list(shapely.to_wkb(reference_run_boxes(occupied)))
    cells = shapely.buffer(shapely.simplify(shapely.union_all(_run_boxes(occupied)), 1.0), 3.0, join_style="mitre")
    parts = shapely.orient_polygons(np.asarray(shapely.get_parts(cells)), exterior_cw=False)
    corners, neighbours = convex_corners(parts)
    expected_corners, expected_neighbours = reference_convex_corners(parts)
    assert corners.tobytes() == expected_corners.tobytes()
    assert neighbours.tobytes() == expected_neighbours.tobytes()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds)
def test_roadmap_graph_equals_the_reference(world) -> None:
    occupied = lidar_like(world[0], 128, *world[1:])
    belief = BeliefMap.empty(128, 128)
    belief.cells[occupied] = OCCUPIED
    roadmap = build_roadmap(belief, 3.0, 2.0, 1.0)
    expected = reference_graph(roadmap)
    graph = roadmap.graph.tocsr()
    assert graph.shape == expected.shape
    assert (graph != expected).nnz == 0
    assert np.array_equal(graph.indptr, expected.indptr) and np.array_equal(graph.indices, expected.indices)
    assert graph.data.tobytes() == expected.data.tobytes()


def reference_path(distances: SourceDistances, source: int, target: np.ndarray, via: int) -> np.ndarray:
    start = distances.sources[source]
    head = [start] if distances._escape_length[source] == 0 else [start, distances._launch[source]]
    chain, node = [], int(via)
    while 0 <= node < len(distances.roadmap.vertices):
        chain.append(distances.roadmap.vertices[node])
        node = int(distances._predecessor[source][node])
    points = np.array([*head, *chain[::-1], target])
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.any(points[1:] != points[:-1], axis=1)
    points = points[keep]
    # a shallow start leaves along its way (``SourceDistances._leaves_along``)
    if len(head) == 2 and len(points) >= 3 and distances._leaves_along(source, points[2]):
        points = np.delete(points, 1, axis=0)
    return points


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds, st.integers(0, 2**32 - 1))
def test_remembered_routes_give_the_reference_paths(world, seed) -> None:
    """Paths through a remembered (source, last vertex) route equal the ones built afresh, also
    for a target on the last vertex or on the source, and a returned path is the caller's own."""
    belief = BeliefMap.empty(96, 96)
    belief.cells[lidar_like(world[0], 96, *world[1:])] = OCCUPIED
    roadmap = build_roadmap(belief, 3.0, 2.0, 1.0)
    rng = np.random.default_rng(seed)
    sources = rng.uniform(0, 96, size=(3, 2))
    distances = roadmap.distances_from(sources)
    targets = rng.uniform(0, 96, size=(40, 2))
    if len(roadmap.vertices):
        targets[:5] = roadmap.vertices[rng.integers(0, len(roadmap.vertices), size=5)]
    targets[5] = sources[0]
    for _ in range(2):  # the second round is answered from the remembered routes
        for source in range(3):
            _, via = distances.to(source, targets)
            for target, last in zip(targets, via, strict=True):
                path = distances.path(source, target, int(last))
                assert path.tobytes() == reference_path(distances, source, target, int(last)).tobytes()
                path[:] = -1.0  # the caller may change it
