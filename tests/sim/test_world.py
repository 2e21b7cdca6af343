"""The ground-truth world: validation, convex pieces, the pymunk space."""

import numpy as np
import pymunk
import pytest
import shapely
from shapely.geometry import Polygon

from sim.physics import Physics
from sim.sensing import Lidar
from sim.world import World, WorldError, convex_pieces, validate_obstacle

L_SHAPE = [(100, 100), (160, 100), (160, 120), (120, 120), (120, 160), (100, 160)]


def test_self_intersecting_polygon_is_rejected_by_name():
    bowtie = [(10, 10), (50, 50), (50, 10), (10, 50)]
    with pytest.raises(WorldError, match=r"obstacle 3: invalid polygon \(Self-intersection"):
        validate_obstacle(bowtie, 3, 100, 100)


def test_polygon_leaving_the_map_is_rejected():
    with pytest.raises(WorldError, match="obstacle 0: leaves the 100x100 map"):
        validate_obstacle([(90, 90), (120, 90), (120, 95)], 0, 100, 100)


def test_too_few_vertices_are_rejected():
    with pytest.raises(WorldError, match="obstacle 1: needs at least 3"):
        validate_obstacle([(1, 1), (2, 2)], 1, 100, 100)


def test_concave_obstacle_splits_into_convex_pieces_covering_it_exactly():
    polygon = Polygon(L_SHAPE)
    pieces = convex_pieces(polygon)
    assert len(pieces) > 1
    for piece in pieces:
        assert piece.convex_hull.area == pytest.approx(piece.area)
    union = shapely.union_all(pieces)
    assert union.symmetric_difference(polygon).area == pytest.approx(0.0, abs=1e-6)


def test_space_holds_walls_and_every_convex_piece_as_static_shapes():
    world = World.from_vertices(200, 200, [L_SHAPE, [(20, 20), (40, 20), (40, 40), (20, 40)]])
    physics = Physics(world, np.array([[180.0, 180.0]]), radius=2.0, max_speed=10.0, dt=0.05)
    static = [s for s in physics.space.shapes if s.body.body_type == pymunk.Body.STATIC]
    assert len(static) == 4 + len(world.convex_pieces())
    assert all(isinstance(s, pymunk.Poly) for s in static)


def test_ray_into_the_notch_of_an_l_shape_does_not_hit_the_notch():
    world = World.from_vertices(200, 200, [L_SHAPE])
    physics = Physics(world, np.array([[150.0, 150.0]]), radius=2.0, max_speed=10.0, dt=0.05)
    lidar = Lidar(physics.space, sensing_range=20.0, rays=8)
    # From (150, 150) the notch [120,160]x[120,160] is empty: the rays going -x and -y
    # reach the arms at x = 120 and y = 120, 30 away, so they end at full range.
    scan = lidar.scan(np.array([[150.0, 150.0]]))
    assert not scan.hits.any()
    # The diagonal ray reaches the inner corner (120, 120), 30*sqrt(2) away.
    diagonal = Lidar(physics.space, sensing_range=50.0, rays=8).scan(np.array([[150.0, 150.0]]))
    assert diagonal.hits[5] and diagonal.ranges[5] == pytest.approx(30 * np.sqrt(2), abs=1e-6)
    # Handed to pymunk whole, the L would have been filled to its hull, notch included.
    assert pymunk.Poly(None, L_SHAPE).point_query((150, 150)).distance < 0


def test_occupied_mask_marks_cells_whose_centre_is_inside():
    world = World.from_vertices(20, 10, [[(2, 2), (5, 2), (5, 4), (2, 4)]])
    mask = world.occupied_mask
    assert mask.shape == (10, 20)
    assert mask[2:4, 2:5].all()
    assert mask.sum() == 6
