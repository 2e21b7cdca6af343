"""The vectorised lidar against pymunk's ``segment_query_first``, ray by ray, on random worlds."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.physics import Physics
from sim.sensing import Lidar
from sim.world import World

SIZE = 100


@st.composite
def convex_obstacles(draw: st.DrawFn) -> list[np.ndarray]:
    """Up to 8 random convex polygons (3 to 7 corners) inside the map; they may overlap."""
    outlines = []
    for _ in range(draw(st.integers(0, 8))):
        centre = np.array([draw(st.floats(12, SIZE - 12)), draw(st.floats(12, SIZE - 12))])
        radius = draw(st.floats(1.0, 10.0))
        corners = draw(st.integers(3, 7))
        turn = np.sort(np.asarray(draw(st.lists(st.floats(0, 2 * np.pi), min_size=corners, max_size=corners))))
        turn = turn + np.arange(corners) * 0.3  # keep corners apart so the hull keeps them all
        points = centre + radius * np.column_stack([np.cos(turn), np.sin(turn)])
        outlines.append(points)
    return outlines


def _fractions(scan, sensing_range):  # type: ignore[no-untyped-def]
    return np.linalg.norm(scan.endpoints - scan.origins, axis=1) / sensing_range


@settings(max_examples=60, deadline=None)
@given(
    convex_obstacles(),
    st.lists(st.tuples(st.floats(0.5, SIZE - 0.5), st.floats(0.5, SIZE - 0.5)), min_size=1, max_size=6),
    st.floats(1.0, 60.0),
    st.integers(1, 200),
)
def test_fast_scan_returns_the_hits_of_segment_query_first(outlines, positions, sensing_range, rays):
    """Same hit flags; same hit fraction to 1e-9. Positions may lie inside obstacles
    (pymunk then reports alpha 0) and rays may leave the map (the boundary walls)."""
    try:
        world = World.from_vertices(SIZE, SIZE, outlines)
    except ValueError:
        return  # a drawn polygon that shapely rejects is not a world
    at = np.asarray(positions, dtype=float)
    physics = Physics(world, at, radius=0.4, max_speed=1.0, dt=0.1)
    lidar = Lidar(physics.space, sensing_range, rays)
    fast, reference = lidar.scan(at), lidar.scan_reference(at)
    assert (fast.hits == reference.hits).all()
    assert np.abs(_fractions(fast, sensing_range) - _fractions(reference, sensing_range)).max() <= 1e-9
    assert np.array_equal(fast.origins, reference.origins)


def test_a_ray_from_inside_an_obstacle_hits_at_its_start():
    world = World.from_vertices(SIZE, SIZE, [[(40, 40), (60, 40), (60, 60), (40, 60)]])
    at = np.array([[50.0, 50.0]])
    physics = Physics(world, np.array([[10.0, 10.0]]), radius=0.4, max_speed=1.0, dt=0.1)
    lidar = Lidar(physics.space, 20.0, 16)
    fast, reference = lidar.scan(at), lidar.scan_reference(at)
    assert reference.hits.all() and fast.hits.all()
    assert np.allclose(fast.endpoints, at)
