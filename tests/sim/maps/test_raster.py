"""Raster -> polygons: exact tracing, simplification within a cell, valid convex pieces."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from sim.coverage import reachable_mask
from sim.maps import FREE, OCCUPIED, UNKNOWN, MapError, MapFrame, OccupancyRaster
from sim.maps.raster import (
    _keeps_tolerance,
    _simplified_rings,
    obstacle_polygons,
    touched_cells,
    trace_cells,
    world_from_raster,
)
from sim.world import convex_pieces

masks = arrays(np.bool_, st.tuples(st.integers(1, 24), st.integers(1, 24)))


def _cells(mask: np.ndarray) -> shapely.Geometry:
    rows, cols = np.nonzero(mask)
    return shapely.union_all(shapely.box(cols, rows, cols + 1, rows + 1))


def _blobs(mask: np.ndarray) -> np.ndarray:
    """Blobs with diagonal, staircase outlines, which simplification straightens."""
    return ndimage.binary_dilation(mask, iterations=2) & ~ndimage.binary_erosion(mask)


def _dropped_ring_start() -> np.ndarray:
    """A counter-example hypothesis found: GEOS drops the first corner (1, 13) of the upper blob's
    outline and joins (5, 12)-(0, 14), which passes 1.11 cells from the blob's corner (2, 12)."""
    mask = np.zeros((16, 17), bool)
    mask[1, 0] = mask[14, 2] = mask[14, 4] = True
    return mask


@settings(max_examples=80, deadline=None)
@given(masks)
def test_tracing_is_exact(mask):
    traced = shapely.union_all(trace_cells(mask)) if mask.any() else shapely.Polygon()
    assert abs(traced.area - mask.sum()) < 1e-9
    if mask.any():
        assert traced.symmetric_difference(_cells(mask)).area < 1e-9


@settings(max_examples=80, deadline=None)
@given(masks, st.booleans())
@example(_dropped_ring_start(), True)
def test_simplified_polygons_lie_within_one_cell_of_the_obstacle_cells(mask, smooth):
    if smooth:
        mask = _blobs(mask)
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


def test_an_outline_whose_ring_start_is_dropped_too_far_is_simplified_again():
    mask = _blobs(_dropped_ring_start())
    cells, union = _cells(mask), shapely.union_all(obstacle_polygons(mask))
    assert cells.difference(union.buffer(1.0)).area < 1e-9
    assert union.difference(cells.buffer(1.0)).area < 1e-9
    (blob,) = (traced for traced in trace_cells(mask) if traced.bounds[1] >= 12)
    assert not _keeps_tolerance(blob, shapely.Polygon([(5, 12), (0, 14), (1, 16), (6, 16), (7, 15)]), 0.75)
    assert _keeps_tolerance(blob, shapely.Polygon([(1, 13), (0, 14), (1, 16), (6, 16), (7, 15), (5, 12)]), 0.75)


def test_closed_line_douglas_peucker_keeps_its_bound_and_foreign_vertices_fail_it():
    mask = _blobs(np.random.default_rng(3).random((40, 40)) < 0.1)
    assert all(_keeps_tolerance(traced, _simplified_rings(traced, 0.75), 0.75) for traced in trace_cells(mask))
    (square,) = trace_cells(np.ones((2, 2), bool))  # clockwise, with the edges' midpoints
    assert _keeps_tolerance(square, shapely.Polygon([(0, 0), (0, 2), (2, 2), (2, 0)]), 0.75)
    assert not _keeps_tolerance(square, shapely.Polygon([(0, 0), (0, 2.5), (2, 2), (2, 0)]), 0.75)  # not a corner
    assert not _keeps_tolerance(square, shapely.Polygon([(0, 0), (2, 0), (2, 2), (0, 2)]), 0.75)  # out of order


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


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(1, 9), st.integers(1, 9))),
    st.sampled_from([0.3, 0.5, 0.7, 1.0, 1.5, 2.5]),
)
def test_touched_cells_are_the_world_cells_an_obstacle_pixel_overlaps(obstacle, scale):
    from sim.maps.raster import touched_cells

    rows, cols = obstacle.shape
    width, height = max(1, round(cols * scale)), max(1, round(rows * scale))
    touched = touched_cells(obstacle, scale, width, height)
    for i in range(height):
        for j in range(width):
            if i / scale >= rows - 1e-9 or j / scale >= cols - 1e-9:  # beyond the raster: walled off
                assert touched[i, j]
                continue
            overlaps = [
                obstacle[p, q]
                for p in range(rows)
                for q in range(cols)
                if p < (i + 1) / scale - 1e-9 and p + 1 > i / scale + 1e-9
                and q < (j + 1) / scale - 1e-9 and q + 1 > j / scale + 1e-9
            ]  # fmt: skip
            assert touched[i, j] == any(overlaps), (i, j)


def test_despeckle_frees_small_specks_in_free_space_only():
    from sim.maps.raster import despeckled

    cells = np.full((12, 12), FREE, np.uint8)
    cells[:, 0] = UNKNOWN  # the edge of the mapped area
    cells[5, 1] = OCCUPIED  # a speck beside unknown: kept
    cells[2, 5] = OCCUPIED  # a single pixel
    cells[8, 6:8] = OCCUPIED  # two pixels, 8-connected to a third
    cells[9, 8] = OCCUPIED
    cells[:, 11] = OCCUPIED  # a wall
    raster = OccupancyRaster(cells, MapFrame(), "specks")
    once = despeckled(raster, 1).cells
    assert once[2, 5] == FREE and once[8, 6] == OCCUPIED and once[5, 1] == OCCUPIED
    thrice = despeckled(raster, 3).cells
    assert thrice[8, 6] == thrice[8, 7] == thrice[9, 8] == FREE
    assert thrice[5, 1] == OCCUPIED and np.all(thrice[:, 11] == OCCUPIED) and np.all(thrice[:, 0] == UNKNOWN)
    assert np.array_equal(raster.cells, cells)  # the input is left alone


def test_despeckle_frees_small_unknown_specks_that_only_free_cells_surround():
    from sim.maps.raster import despeckled

    cells = np.full((12, 12), FREE, np.uint8)
    cells[3, 3] = UNKNOWN  # a cell no beam crossed: freed
    cells[6, 6:8] = UNKNOWN  # two of them: freed at 2, kept at 1
    cells[:, 11] = OCCUPIED
    cells[4, 10] = UNKNOWN  # beside the wall: kept
    cells[0, 5] = UNKNOWN  # at the raster's edge: kept
    raster = OccupancyRaster(cells, MapFrame(), "grey dots")
    once, twice = despeckled(raster, 1).cells, despeckled(raster, 2).cells
    assert once[3, 3] == FREE and once[6, 6] == once[6, 7] == UNKNOWN
    assert twice[6, 6] == twice[6, 7] == FREE
    assert twice[4, 10] == twice[0, 5] == UNKNOWN and np.all(twice[:, 11] == OCCUPIED)


@settings(max_examples=60, deadline=None)
@given(masks, st.sampled_from([1.0, 2.0, 0.75]))
@example(np.eye(12, dtype=bool), 1.0)  # a one-pixel diagonal wall: simplified to half-pixel triangles
def test_every_obstacle_pixel_makes_the_cells_it_touches_occupied(mask, scale):
    cells = np.where(mask, OCCUPIED, FREE).astype(np.uint8)
    if not (cells == FREE).any():
        return
    file_map = world_from_raster(OccupancyRaster(cells, MapFrame(), "walls.pgm"), scale)
    world = file_map.world
    touched = touched_cells(file_map.raster.cells != FREE, scale, world.width, world.height)
    assert np.all(world.occupied_mask[touched])


def test_a_one_pixel_diagonal_wall_seals_the_room_behind_it_from_coverage():
    cells = np.full((40, 40), FREE, np.uint8)
    cells[[0, -1], :] = cells[:, [0, -1]] = OCCUPIED
    cells[np.arange(40), np.arange(40)] = OCCUPIED  # 8-connected: the rooms meet at pixel corners only
    world = world_from_raster(OccupancyRaster(cells, MapFrame(), "diagonal.pgm")).world
    below = np.triu(np.ones((40, 40), bool), 1) & (cells == FREE)  # y < x: the start's side
    np.testing.assert_array_equal(reachable_mask(world, np.array([[30.5, 10.5]])), below)
