"""ROS map_server maps: the map_saver round trip, pixel modes, origin and flip."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from sim.config import WorldConfig
from sim.maps import FREE, OCCUPIED, UNKNOWN, load_map, load_raster, write_map_saver
from sim.maps.ros import occupancy_values
from tests.sim.maps.mapfiles import asymmetric_cells, office_cells, write_pgm, write_yaml

CONFIG = WorldConfig(path="map.yaml")


def test_a_map_saver_map_loads_back_to_the_same_occupancy(tmp_path):
    cells = office_cells(80, 64)
    image = write_map_saver(cells, tmp_path / "office.yaml")
    pixels = np.asarray(Image.open(image))
    assert set(np.unique(pixels)) == {0, 205, 254}  # the map_saver convention
    raster = load_raster(tmp_path / "office.yaml", CONFIG)
    np.testing.assert_array_equal(raster.cells, cells)


def test_the_world_of_a_rectilinear_map_is_its_raster_cell_for_cell(tmp_path):
    cells = office_cells(80, 64)
    write_map_saver(cells, tmp_path / "office.yaml")
    file_map = load_map(tmp_path / "office.yaml", CONFIG)
    np.testing.assert_array_equal(file_map.world.occupied_mask, file_map.raster.cells != FREE)
    assert (file_map.world.width, file_map.world.height) == (72, 56)  # cropped to the known cells


# one row of grey values: white, light grey, map_saver's unknown grey, mid grey, dark grey, black
GREYS = np.array([[255, 230, 205, 128, 60, 0]], dtype=np.uint8)


@pytest.mark.parametrize(
    ("mode", "negate", "expected"),
    [
        # p = (255 - v)/255 = 0, .098, .196, .498, .765, 1; free if p < .196, occupied if p > .65
        ("trinary", 0, [0, 0, -1, -1, 100, 100]),
        ("trinary", 1, [100, 100, 100, -1, -1, 0]),  # negate: v -> 255 - v, thresholds unchanged
        ("scale", 0, [0, 0, 1, 1 + int(98 * (0.498039 - 0.196) / (0.65 - 0.196)), 100, 100]),
        ("raw", 0, [-1, -1, -1, -1, 60, 0]),  # the value itself; above 100 is unknown
        ("raw", 1, [0, 25, 50, -1, -1, -1]),
    ],
)
def test_each_mode_and_negate_follow_map_server(tmp_path, mode, negate, expected):
    write_pgm(tmp_path / "row.pgm", GREYS)
    values = occupancy_values(GREYS.astype(float), None, mode, bool(negate), 0.65, 0.196)
    assert values.tolist() == [expected]
    write_yaml(tmp_path / "row.yaml", "row.pgm", mode=mode, negate=negate)
    raster = load_raster(tmp_path / "row.yaml", CONFIG)
    # the world's rule: -1 unknown, 50 and above an obstacle, below 50 free
    assert raster.cells.tolist() == [[UNKNOWN if v < 0 else OCCUPIED if v >= 50 else FREE for v in expected]]


def test_scale_mode_makes_transparent_pixels_unknown(tmp_path):
    rgba = np.zeros((1, 3, 4), np.uint8)
    rgba[0, :, :3] = [[255, 255, 255], [180, 180, 180], [180, 180, 180]]  # p = .294: occupancy 22
    rgba[0, :, 3] = [255, 255, 0]
    Image.fromarray(rgba, "RGBA").save(tmp_path / "alpha.png")
    write_yaml(tmp_path / "alpha.yaml", "alpha.png", mode="scale")
    assert load_raster(tmp_path / "alpha.yaml", CONFIG).cells.tolist() == [[FREE, FREE, UNKNOWN]]
    write_yaml(tmp_path / "alpha.yaml", "alpha.png", mode="trinary")
    assert load_raster(tmp_path / "alpha.yaml", CONFIG).cells.tolist() == [[FREE, UNKNOWN, UNKNOWN]]


def test_image_row_0_is_the_top_and_origin_is_the_lower_left_corner(tmp_path):
    cells = asymmetric_cells()
    pixels = np.where(cells == FREE, 254, 0).astype(np.uint8)[::-1]  # image rows: top first
    assert (pixels[3:6, 5:9] == 0).all()  # the block is near the top-left of the picture
    write_pgm(tmp_path / "asym.pgm", pixels)
    write_yaml(tmp_path / "asym.yaml", "asym.pgm", resolution=0.5, origin=[-3.0, 2.0, 0.0])
    file_map = load_map(tmp_path / "asym.yaml", CONFIG)
    world = file_map.world
    assert (world.width, world.height) == (40, 30)
    occupied = world.occupied_mask
    assert occupied[24:27, 5:9].all() and occupied[1:-1, 1:-1].sum() == 12  # top-left in the world too
    # the block's lower-left corner: pixel column 5, image row 5 -> 5 + 0.5 file units
    np.testing.assert_allclose(file_map.frame.to_file([[5.0, 24.0]]), [[-3.0 + 5 * 0.5, 2.0 + 24 * 0.5]])
    np.testing.assert_allclose(file_map.frame.to_world([[-3.0, 2.0]]), [[0.0, 0.0]])


def test_origin_yaw_rotates_file_coordinates(tmp_path):
    write_map_saver(asymmetric_cells(), tmp_path / "asym.yaml")
    write_yaml(tmp_path / "asym.yaml", "asym.pgm", resolution=1.0, origin=[10.0, 0.0, float(np.pi / 2)])
    frame = load_map(tmp_path / "asym.yaml", CONFIG).frame
    np.testing.assert_allclose(frame.to_file([[3.0, 1.0]]), [[9.0, 3.0]], atol=1e-12)  # x axis points up
    np.testing.assert_allclose(frame.to_world(frame.to_file([[7.5, 2.5]])), [[7.5, 2.5]])


def test_scale_multiplies_the_world(tmp_path):
    write_map_saver(asymmetric_cells(), tmp_path / "asym.yaml")
    file_map = load_map(tmp_path / "asym.yaml", WorldConfig(path="asym.yaml", scale=2.5))
    assert (file_map.world.width, file_map.world.height) == (100, 75)
    assert file_map.world.occupied_mask[62:66, 14:21].all()  # the block at 2.5 map units per pixel
    np.testing.assert_allclose(file_map.frame.to_world([[5 * 0.05, 24 * 0.05]]), [[12.5, 60.0]])
