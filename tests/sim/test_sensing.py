"""The segment-query lidar against analytic distances."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.physics import Physics
from sim.sensing import Lidar
from sim.world import World


def _lidar(world: World, at: np.ndarray, rays: int = 360, sensing_range: float = 20.0) -> tuple[Physics, Lidar]:
    physics = Physics(world, at, radius=2.0, max_speed=10.0, dt=0.05)
    return physics, Lidar(physics.space, sensing_range, rays)


def test_wall_at_a_known_distance():
    world = World.from_vertices(100, 100, [[(60, 0), (62, 0), (62, 100), (60, 100)]])
    _, lidar = _lidar(world, np.array([[48.0, 50.0]]))
    scan = lidar.scan(np.array([[48.0, 50.0]]))
    angles = np.arctan2(*(scan.endpoints - scan.origins)[:, ::-1].T)
    for ray in np.flatnonzero(np.abs(angles) < math.radians(50)):
        expected = 12.0 / math.cos(angles[ray])
        if expected <= 20.0:
            assert scan.hits[ray]
            assert scan.ranges[ray] == pytest.approx(expected, abs=1e-6)


def test_disc_at_a_known_distance():
    centre, disc_radius = np.array([50.0, 50.0]), 8.0
    corners = 128
    theta = np.arange(corners) * 2 * np.pi / corners
    disc = np.column_stack([centre[0] + disc_radius * np.cos(theta), centre[1] + disc_radius * np.sin(theta)])
    world = World.from_vertices(100, 100, [disc])
    at = np.array([[35.0, 50.0]])
    _, lidar = _lidar(world, at, rays=720)
    scan = lidar.scan(at)
    direction = scan.endpoints - scan.origins
    angles = np.arctan2(direction[:, 1], direction[:, 0])
    offset = 15.0
    for ray in np.flatnonzero(np.abs(angles) < math.asin(disc_radius / offset) * 0.95):
        a = angles[ray]
        # ray-circle intersection from distance `offset`
        expected = offset * math.cos(a) - math.sqrt(disc_radius**2 - (offset * math.sin(a)) ** 2)
        assert scan.hits[ray]
        assert scan.ranges[ray] == pytest.approx(expected, abs=0.02)  # polygonal disc: sagitta < 0.003


def test_robots_do_not_block_each_others_rays():
    world = World(100, 100, ())
    positions = np.array([[50.0, 50.0], [55.0, 50.0]])
    _, lidar = _lidar(world, positions, rays=64)
    scan = lidar.scan(positions)
    assert not scan.hits.any()
    assert np.allclose(scan.ranges, 20.0)


@settings(max_examples=30, deadline=None)
@given(st.floats(5, 95), st.floats(5, 95), st.floats(1, 40))
def test_a_ray_is_never_longer_than_its_range(x, y, sensing_range):
    world = World.from_vertices(100, 100, [[(40, 40), (60, 40), (60, 60), (40, 60)]])
    at = np.array([[x, y]])
    _, lidar = _lidar(world, at, rays=90, sensing_range=sensing_range)
    scan = lidar.scan(at)
    assert (scan.ranges <= sensing_range + 1e-9).all()
    assert np.allclose(scan.ranges[~scan.hits], sensing_range)
