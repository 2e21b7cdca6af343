"""Raster -> polygons: exact tracing, simplification within a cell, valid convex pieces."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from sim.maps import FREE, OCCUPIED, UNKNOWN, MapError, MapFrame, OccupancyRaster
from sim.maps.raster import obstacle_polygons, trace_cells, world_from_raster
from sim.world import convex_pieces

masks = arrays(np.bool_, st.tuples(st.integers(1, 24), st.integers(1, 24)))


def _cells(mask: np.ndarray) -> shapely.Geometry:
    rows, cols = np.nonzero(mask)
    return shapely.union_all(shapely.box(cols, rows, cols + 1, rows + 1))


@settings(max_examples=80, deadline=None)
@given(masks)
def test_tracing_is_exact(mask):
    traced = shapely.union_all(trace_cells(mask)) if mask.any() else shapely.Polygon()
    assert abs(traced.area - mask.sum()) < 1e-9
    if mask.any():
        assert traced.symmetric_difference(_cells(mask)).area < 1e-9


@settings(max_examples=80, deadline=None)
@given(masks, st.booleans())
def test_simplified_polygons_lie_within_one_cell_of_the_obstacle_cells(mask, smooth):
    if smooth:  # blobs with diagonal, staircase outlines, which simplification straightens
        mask = ndimage.binary_dilation(mask, iterations=2) & ~ndimage.binary_erosion(mask)
    polygons = obstacle_polygons(mask)
    if not mask.any():
        assert polygons == []
        return
    cells, union = _cells(mask), shapely.union_all(polygons)
    assert union.difference(cells.buffer(1.0)).area < 1e-9  # nothing more than a cell beyond the raster
    assert cells.difference(union.buffer(1.0)).area < 1e-9  # no obstacle cell further than a cell from it
    height, width = mask.shape
    for polygon in polygons:
        assert polygon.is_valid and not polygon.interiors
        assert shapely.box(0, 0, width, height).buffer(1e-9).covers(polygon)
        pieces = convex_pieces(polygon)  # what pymunk gets
        assert all(piece.convex_hull.area - piece.area < 1e-6 for piece in pieces)
        assert abs(sum(piece.area for piece in pieces) - polygon.area) < 1e-6


def test_a_staircase_becomes_a_straight_wall():
    mask = np.tri(40, dtype=bool)  # 45-degree staircase
    (polygon,) = obstacle_polygons(mask)
    assert len(polygon.exterior.coords) <= 6


def test_free_rooms_inside_an_unknown_sea_are_cut_into_hole_free_pieces():
    cells = np.full((50, 50), UNKNOWN, np.uint8)
    cells[10:20, 10:20] = FREE
    cells[30:40, 25:45] = FREE
    file_map = world_from_raster(OccupancyRaster(cells, MapFrame(), "rooms.pgm"))
    assert all(not polygon.interiors for polygon in file_map.world.obstacles)
    np.testing.assert_array_equal(file_map.world.occupied_mask, file_map.raster.cells != FREE)
    assert file_map.frame.offset == (10, 10)  # cropped to the known cells


def test_a_map_without_free_cells_is_refused():
    cells = np.full((8, 8), OCCUPIED, np.uint8)
    try:
        world_from_raster(OccupancyRaster(cells, MapFrame(), "walls.pgm"))
    except MapError as error:
        assert str(error) == "walls.pgm: no free cell; the map needs somewhere to explore"
    else:
        raise AssertionError("no error")


coordinates = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(coordinates, coordinates), st.tuples(coordinates, coordinates, st.floats(-np.pi, np.pi)),
    st.floats(0.01, 2.0), st.floats(0.1, 8.0), st.tuples(st.integers(0, 500), st.integers(0, 500)),
)  # fmt: skip
def test_file_and_world_coordinates_round_trip(point, origin, resolution, scale, offset):
    frame = MapFrame(resolution, origin, scale, offset)
    np.testing.assert_allclose(frame.to_file(frame.to_world([point])), [point], atol=1e-6)
