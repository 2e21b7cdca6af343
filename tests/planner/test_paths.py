"""Inflated obstacles, the visibility graph and shortest paths on the known map."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from core.polyline import path_length, point_along
from planner.belief import OCCUPIED, BeliefMap
from planner.outline import tangent_at, tangent_planes
from planner.paths import ESCAPE_PUSH, Roadmap, build_roadmap
from tests.planner.worlds import boxes_world, known_belief

INFLATION = 3.0
SIZE = 64


def distance_to_cells(points: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """Brute force: distance from each point to the nearest occupied cell square."""
    rows, cols = np.nonzero(occupied)
    dx = np.maximum(np.maximum(cols[None] - points[:, 0, None], points[:, 0, None] - cols[None] - 1), 0)
    dy = np.maximum(np.maximum(rows[None] - points[:, 1, None], points[:, 1, None] - rows[None] - 1), 0)
    return np.sqrt(dx**2 + dy**2).min(axis=1, initial=np.inf)


def brute_force_distance(roadmap: Roadmap, start: np.ndarray, goal: np.ndarray) -> float:
    """Dijkstra over every ring vertex of the (slightly grown) obstacles, every edge tested alone."""
    grown = roadmap.obstacles.buffer(0.05, join_style="mitre")
    nodes = [start, goal]
    if not grown.is_empty:
        nodes += [c for c in shapely.get_coordinates(grown) if roadmap.in_map(c[None])[0]]
    nodes = np.array(nodes)
    count = len(nodes)
    weights = np.zeros((count, count))
    for i in range(count):
        for j in range(i + 1, count):
            segment = shapely.LineString([nodes[i], nodes[j]])
            if not segment.intersects(roadmap.obstacles):
                weights[i, j] = weights[j, i] = max(np.linalg.norm(nodes[i] - nodes[j]), 1e-9)
    return float(dijkstra(csr_matrix(weights), indices=0)[1])


boxes = st.lists(
    st.tuples(st.integers(4, SIZE - 12), st.integers(4, SIZE - 12), st.integers(1, 10), st.integers(1, 10)),
    min_size=1,
    max_size=4,
)


def world_from(spec: list[tuple[int, int, int, int]]) -> np.ndarray:
    return boxes_world(SIZE, SIZE, [(x, y, x + w, y + h) for x, y, w, h in spec])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes, st.lists(st.tuples(st.floats(0, SIZE), st.floats(0, SIZE)), min_size=1, max_size=20))
def test_inflated_obstacles_cover_every_close_point(spec, points) -> None:
    occupied = world_from(spec)
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    points = np.array(points)
    close = distance_to_cells(points, occupied) < INFLATION
    assert not np.any(roadmap.is_clear(points) & close)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(st.integers(16, 40), st.integers(0, SIZE - 8), st.integers(1, 6), st.integers(4, 40)),
        min_size=1,
        max_size=4,
    ),
    st.tuples(st.floats(3, 14), st.floats(3, SIZE - 3)),
    st.tuples(st.floats(50, SIZE - 3), st.floats(3, SIZE - 3)),
)
def test_paths_avoid_obstacles_and_are_shortest(spec, start, goal) -> None:
    occupied = world_from(spec)
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    start, goal = np.array(start), np.array(goal)
    if not roadmap.is_clear(np.array([start, goal])).all():
        return
    distances = roadmap.distances_from(start[None])
    distance, via = distances.to(0, goal[None])
    expected = brute_force_distance(roadmap, start, goal)
    if not np.isfinite(expected):
        assert not np.isfinite(distance[0])
        return
    # Never longer than the brute force; shorter only by what growing its corners by 0.05
    # costs the brute force (about 0.1 a corner); the path is checked below to miss the obstacles.
    assert expected - 0.5 <= distance[0] <= expected + 1e-6
    path = distances.path(0, goal, int(via[0]))
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    assert abs(path_length(path) - distance[0]) < 1e-9
    if len(path) > 1:
        assert not shapely.LineString(path).intersects(roadmap.obstacles)
    samples = np.concatenate([point_along(path, s)[0][None] for s in np.arange(0, path_length(path) + 0.25, 0.25)])
    assert distance_to_cells(samples, occupied).min() >= INFLATION


def test_wall_forces_a_detour() -> None:
    occupied = boxes_world(SIZE, SIZE, [(30, 0, 33, 50)])
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    distances = roadmap.distances_from(np.array([[10.0, 10.0]]))
    distance, via = distances.to(0, np.array([[50.0, 10.0], [10.0, 30.0]]))
    assert distance[1] == 20.0 and via[1] == -1  # in plain sight: a straight segment
    assert distance[0] > 2 * 40 and via[0] >= 0  # round the wall's end at y = 50 + inflation


def test_sealed_room_is_unreachable() -> None:
    occupied = boxes_world(SIZE, SIZE, [(20, 20, 44, 22), (20, 42, 44, 44), (20, 20, 22, 44), (42, 20, 44, 44)])
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    distance, _ = roadmap.distances_from(np.array([[32.0, 32.0]])).to(0, np.array([[5.0, 5.0], [35.0, 30.0]]))
    assert np.isinf(distance[0]) and np.isfinite(distance[1])


def test_start_inside_inflation_can_leave() -> None:
    occupied = boxes_world(SIZE, SIZE, [(30, 10, 33, 50)])
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    start = np.array([[34.5, 30.0]])  # 1.5 from the wall: inside the inflated obstacle
    assert not roadmap.is_clear(start)[0]
    distance, _ = roadmap.distances_from(start).to(0, np.array([[50.0, 30.0], [10.0, 30.0]]))
    assert np.isfinite(distance).all()
    assert distance[0] == pytest.approx(15.5, abs=0.1)
    assert distance[1] > 2 * 20.0  # it leaves the way it came: round the wall, not through it


def test_shallow_start_leaves_along_its_way() -> None:
    """A robot a hair inside the inflation (tracking error) heads straight along the wall; one
    deeper in first steps out by the shortest way (``distances.SHALLOW``)."""
    occupied = boxes_world(SIZE, SIZE, [(30, 10, 33, 50)])
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    goal = np.array([40.0, 5.0])  # below the wall's end, on the robot's side
    for start, direct in (([36.9, 30.0], True), ([35.0, 30.0], False)):
        distances = roadmap.distances_from(np.array([start]))
        _, via = distances.to(0, goal[None])
        path = distances.path(0, goal, int(via[0]))
        assert path[0].tolist() == start
        # the shortest way out is +x; along the way the first leg goes down and right
        assert (len(path) == 2) == direct
        if not direct:
            assert path[1][0] > start[0] and abs(path[1][1] - start[1]) < 1e-6


def test_start_a_hair_outside_an_edge_still_plans() -> None:
    """A robot a hair outside the inflated outline, in the strip where the tangent test fails at
    both corners of the edge (the vertices sit ``VERTEX_PUSH`` out), is still connected: on the
    old code its paths were all infinite (soak 11's maze 3712 wedged on it, issue #11)."""
    occupied = boxes_world(SIZE, SIZE, [(30, 10, 33, 50)])
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    right = float(np.asarray(roadmap.obstacles.exterior.coords)[:, 0].max())  # the outline's right edge
    start = np.array([[right + 0.005, 30.0]])
    assert roadmap.is_clear(start)[0]
    away = np.array([[right + 0.05, 30.0]])  # out of the strip: the reference
    target = np.array([[10.0, 30.0]])  # behind the wall
    distance, via = roadmap.distances_from(start).to(0, target)
    reference, _ = roadmap.distances_from(away).to(0, target)
    assert np.isfinite(distance[0]) and distance[0] <= reference[0] + 0.1
    path = roadmap.distances_from(start).path(0, target[0], int(via[0]))
    assert path[0].tolist() == start[0].tolist()
    assert path[1][0] > start[0, 0]  # it steps out, away from the wall
    corner = np.array([[right + 0.013, float(roadmap.vertices[:, 1].min()) + 1.0]])  # near the edge's end
    distance, _ = roadmap.distances_from(corner).to(0, target)
    reference, _ = roadmap.distances_from(corner + [[0.04, 0.0]]).to(0, target)
    assert distance[0] <= reference[0] + 0.1  # on the old code round the far corner: twice the edge
    # a robot that sees a vertex keeps its paths: no launch leg added
    on_trail = roadmap.vertices[np.argmax(roadmap.vertices[:, 0])][None] - np.array([[0.0, 3.0]])
    assert np.array_equal(roadmap.escape(on_trail), on_trail)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes, st.integers(0, 2**32 - 1))
def test_a_hair_outside_plans_as_well_as_a_step_further_out(spec, seed) -> None:
    """Property: a point a hair (under ``NEAR``) outside the outline reaches a target no worse than the
    same point ``ESCAPE_PUSH`` further out, up to the push there and back."""
    roadmap = build_roadmap(known_belief(world_from(spec)), INFLATION, border=2.0)
    if roadmap.obstacles.is_empty:
        return
    rng = np.random.default_rng(seed)
    free = rng.uniform(3.0, SIZE - 3.0, size=(200, 2))
    free = free[roadmap.is_clear(free)][:12]
    if len(free) == 0:
        return
    lines = shapely.shortest_line(roadmap.obstacles, shapely.points(free))
    nearest = shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 0]
    outward = (free - nearest) / np.linalg.norm(free - nearest, axis=1, keepdims=True)
    hair = nearest + rng.uniform(0.001, 0.03, size=(len(free), 1)) * outward
    further = hair + ESCAPE_PUSH * outward
    keep = roadmap.is_clear(hair) & roadmap.is_clear(further)
    target = np.array([[SIZE / 2, 2.5], [2.5, SIZE / 2]])
    for start, out in zip(hair[keep], further[keep], strict=True):
        mine, _ = roadmap.distances_from(start[None]).to(0, target)
        theirs, _ = roadmap.distances_from(out[None]).to(0, target)
        assert np.all(mine <= theirs + 2 * ESCAPE_PUSH + 1e-6)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes, st.integers(0, 2**32 - 1))
def test_shallow_start_never_gets_nearer_the_obstacles(spec, seed) -> None:
    """From a start at most ``SHALLOW`` inside the inflation, the first leg of every path stays at
    least INFLATION - SHALLOW from the known obstacle cells, and every later leg misses the inflation."""
    from planner.distances import SHALLOW

    occupied = world_from(spec)
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    rng = np.random.default_rng(seed)
    across = np.arange(0.1, SIZE, 0.37)
    grid = np.stack(np.meshgrid(across, across), axis=-1).reshape(-1, 2)
    inside = grid[roadmap.part_containing(grid) >= 0]
    depth = shapely.distance(shapely.boundary(roadmap.obstacles), shapely.points(inside))
    starts = inside[(depth <= SHALLOW) & roadmap.in_map(inside)]
    if len(starts) == 0:
        return
    starts = starts[rng.choice(len(starts), size=min(4, len(starts)), replace=False)]
    distances = roadmap.distances_from(starts)
    targets = rng.uniform(2, SIZE - 2, size=(30, 2))
    targets = targets[roadmap.is_clear(targets)]
    for source in range(len(starts)):
        distance, via = distances.to(source, targets)
        for target, last in zip(targets[np.isfinite(distance)], via[np.isfinite(distance)], strict=True):
            path = distances.path(source, target, int(last))
            if len(path) < 2:
                continue
            leg = path[0] + np.linspace(0.0, 1.0, 200)[:, None] * (path[1] - path[0])
            # every point within INFLATION of a cell is inside the inflation (the test above), so a
            # point at most SHALLOW deep is at least INFLATION - SHALLOW from every cell
            assert distance_to_cells(leg, occupied).min() >= INFLATION - SHALLOW - 2e-3
            if len(path) > 2:
                assert roadmap.segments_clear(path[1:-1], path[2:]).all()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes)
def test_escape_leaves_every_inflated_obstacle(spec) -> None:
    # a dense grid of starts finds the concave corners where the outline meets itself
    roadmap = build_roadmap(known_belief(world_from(spec)), INFLATION, border=2.0)
    across = np.arange(0.1, SIZE, 0.35)
    grid = np.stack(np.meshgrid(across, across), axis=-1).reshape(-1, 2)
    inside = grid[roadmap.part_containing(grid) >= 0]
    escaped = roadmap.escape(inside)
    assert np.all(roadmap.part_containing(escaped) == -1)
    depth = shapely.distance(shapely.boundary(roadmap.obstacles), shapely.points(inside))
    assert np.all(np.linalg.norm(escaped - inside, axis=1) <= depth + 0.2)


def test_unknown_space_is_free_and_scattered_hits_join() -> None:
    belief = BeliefMap.empty(SIZE, SIZE)
    belief.cells[10:50:2, 30] = OCCUPIED  # a lidar's dotted wall, every other cell
    roadmap = build_roadmap(belief, INFLATION, border=2.0)
    assert len(shapely.get_parts(roadmap.obstacles)) == 1
    distance, _ = roadmap.distances_from(np.array([[20.0, 30.0]])).to(0, np.array([[40.0, 30.0]]))
    assert distance[0] > 20.0 + 1.0


def test_point_along() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    point, head = point_along(path, 15.0)
    assert np.allclose(point, [10.0, 5.0])
    assert np.allclose(head, [[0, 0], [10, 0], [10, 5]])
    point, head = point_along(path, 100.0)
    assert np.allclose(point, [10.0, 10.0]) and len(head) == 3


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes, st.integers(0, 2**32 - 1))
def test_remembered_answers_equal_fresh_ones(spec, seed) -> None:
    """The roadmap remembers segment and visibility answers; asked again, in any mix of
    old and new queries, it gives what a fresh roadmap and a direct GEOS test give."""
    occupied = world_from(spec)
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, SIZE, size=(30, 2))
    starts, ends = points[:15], points[15:]
    ends[0] = starts[0]  # a segment to itself
    first = roadmap.segments_clear(starts[:8], ends[:8])
    mixed = roadmap.segments_clear(starts[::-1], ends[::-1])
    direct = [
        not shapely.LineString([a, b if np.any(a != b) else a + [1e-9, 0.0]]).intersects(roadmap.obstacles)
        for a, b in zip(starts, ends, strict=True)
    ]
    assert np.array_equal(first, direct[:8]) and np.array_equal(mixed, direct[::-1])
    fresh = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    seen = roadmap._visible_vertices(points[:10])
    assert np.array_equal(roadmap._visible_vertices(points[::-1]), fresh._visible_vertices(points[::-1]))
    assert np.array_equal(seen, fresh._visible_vertices(points[:10]))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes, st.integers(0, 2**32 - 1))
def test_lazy_last_vertex_equals_the_full_minimum(spec, seed) -> None:
    """``to_all`` tries each target's vertices lazily; it must give exactly the minimum
    over the full visibility matrix, ties to the lowest vertex index."""
    occupied = world_from(spec)
    roadmap = build_roadmap(known_belief(occupied), INFLATION, border=2.0)
    rng = np.random.default_rng(seed)
    sources = rng.uniform(2, SIZE - 2, size=(3, 2))
    targets = np.concatenate([rng.uniform(2, SIZE - 2, size=(25, 2)), roadmap.vertices[:3]])
    distances = roadmap.distances_from(sources)
    distance, via = distances.to_all(targets)
    vertex_count = len(roadmap.vertices)
    direct = np.array([[roadmap.segments_clear(s[None], t[None])[0] for t in targets] for s in distances._launch])
    straight = distances._escape_length[:, None] + np.linalg.norm(targets[None] - distances._launch[:, None], axis=2)
    expected_distance = np.where(direct, straight, np.inf)
    expected_via = np.full(expected_distance.shape, -1)
    if vertex_count:
        visible = build_roadmap(known_belief(occupied), INFLATION, border=2.0)._visible_vertices(targets)
        leg = np.where(visible, np.linalg.norm(targets[:, None, :] - roadmap.vertices[None], axis=2), np.inf)
        total = distances._distance[:, :vertex_count, None] + leg.T[None]  # (S, V, Q)
        best = np.argmin(total, axis=1)
        best_total = np.take_along_axis(total, best[:, None, :], axis=1)[:, 0, :]
        blocked = ~direct & np.any(~direct, axis=0)[None]
        expected_distance = np.where(blocked, best_total, expected_distance)
        expected_via = np.where(blocked & np.isfinite(best_total), best, expected_via)
    assert np.array_equal(distance, expected_distance)
    assert np.array_equal(via, expected_via)
    single, single_via = distances.to(1, targets)
    assert np.array_equal(single, distance[1]) and np.array_equal(single_via, via[1])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(1, 40), st.floats(0.0, 0.5))
def test_grown_by_one_is_the_3x3_dilation(seed, height, width, density) -> None:
    from scipy import ndimage

    from planner.outline import _grown_by_one

    mask = np.random.default_rng(seed).random((height, width)) < density
    expected = ndimage.binary_dilation(mask, structure=np.ones((3, 3), dtype=bool))
    assert np.array_equal(_grown_by_one(mask), expected)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 9), st.integers(1, 30))
def test_tangent_planes_is_tangent_at_and_the_leg_is_the_norm(seed: int, count: int, vertices: int) -> None:
    """The x-and-y form used by the lazy last-vertex search gives the same booleans and lengths, bit for bit."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-50, 550, size=(count, 2))
    vertex = rng.uniform(-50, 550, size=(vertices, 2))
    neighbours = vertex[:, None, :] + rng.normal(0, 5, size=(vertices, 2, 2))
    points[0] = vertex[0]  # on a vertex: direction zero, side zero
    dx, dy = points[:, 0, None] - vertex[None, :, 0], points[:, 1, None] - vertex[None, :, 1]
    expected = tangent_at(vertex[None, :, :], points[:, None, :], neighbours[None])
    assert np.array_equal(tangent_planes(dx, dy, neighbours - vertex[:, None, :]), expected)
    leg = np.linalg.norm(points[:, None, :] - vertex[None], axis=2)
    assert np.sqrt(dx * dx + dy * dy).tobytes() == leg.tobytes()
