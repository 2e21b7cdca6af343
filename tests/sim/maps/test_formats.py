"""Bare images, HouseExpo plans, and where a file map's pack starts."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from sim.config import WorldConfig
from sim.maps import FREE, LOADERS, OCCUPIED, load_map, load_raster, write_map_saver
from sim.scenario import Scenario, ScenarioError
from sim.setup import prepare
from tests.sim.maps.mapfiles import office_cells


@pytest.mark.parametrize("suffix", [".pgm", ".png"])
def test_a_bare_image_is_thresholded_at_the_configured_darkness(tmp_path, suffix):
    greys = np.array([[255, 200, 140, 100, 0]], np.uint8)  # darkness 0, .22, .45, .61, 1
    Image.fromarray(greys).save(tmp_path / f"row{suffix}")
    for threshold, expected in ((0.5, [FREE, FREE, FREE, OCCUPIED, OCCUPIED]), (0.2, [FREE] + [OCCUPIED] * 4)):
        config = WorldConfig(path=f"row{suffix}", threshold=threshold)
        assert load_raster(tmp_path / f"row{suffix}", config).cells.tolist() == [expected]


def test_a_colour_png_uses_the_mean_of_its_channels(tmp_path):
    rgb = np.array([[[255, 255, 255], [255, 0, 0], [0, 0, 60]]], np.uint8)  # darkness 0, .67, .92
    Image.fromarray(rgb, "RGB").save(tmp_path / "colour.png")
    assert load_raster(tmp_path / "colour.png", WorldConfig()).cells.tolist() == [[FREE, OCCUPIED, OCCUPIED]]


def _house(tmp_path, verts, **extra):
    path = tmp_path / "house.json"
    xs, ys = zip(*verts, strict=True)
    bbox = {"min": [min(xs), min(ys)], "max": [max(xs), max(ys)]}
    path.write_text(json.dumps({"id": "test", "room_num": 2, "verts": verts, "bbox": bbox, **extra}))
    return path


def test_a_houseexpo_plan_is_free_inside_its_outline(tmp_path):
    # an L-shaped flat, 6 m x 4 m, with the top-right 3 m x 2 m missing
    path = _house(tmp_path, [[1, 1], [7, 1], [7, 3], [4, 3], [4, 5], [1, 5]])
    file_map = load_map(path, WorldConfig(path="house.json", pixels_per_metre=10))
    world = file_map.world
    assert (world.width, world.height) == (62, 42)  # 60 x 40 pixels and a one-pixel wall all round
    free = ~world.occupied_mask
    assert free[1:21, 1:61].all() and free[21:41, 1:31].all()  # the L
    assert not free[21:41, 31:61].any() and not free[0].any() and not free[:, -1].any()
    np.testing.assert_allclose(file_map.frame.to_world([[1.0, 1.0], [7.0, 5.0]]), [[1, 1], [61, 41]])


def test_pixels_per_metre_and_scale_both_size_the_world(tmp_path):
    path = _house(tmp_path, [[0, 0], [5, 0], [5, 5], [0, 5]])
    world = load_map(path, WorldConfig(path="house.json", pixels_per_metre=20, scale=2.0)).world
    assert (world.width, world.height) == (204, 204)


def test_the_default_pack_stands_in_the_largest_free_region(tmp_path):
    cells = np.full((60, 100), OCCUPIED, np.uint8)
    cells[5:25, 5:25] = FREE  # a small room
    cells[5:55, 40:95] = FREE  # the big one, sealed off from the small one
    write_map_saver(cells, tmp_path / "two.yaml")
    setup = prepare(Scenario().replace(map={"path": str(tmp_path / "two.yaml")}))
    assert np.all((setup.starts[:, 0] > 40) & (setup.starts[:, 0] < 95))
    assert setup.unreachable and setup.unreachable[0].cells == 400  # the small room, excluded from coverage


def test_the_default_pack_fits_a_corridor_too_narrow_for_its_grid(tmp_path):
    cells = np.full((20, 200), OCCUPIED, np.uint8)
    cells[4:16, 2:198] = FREE  # 12 wide: a 3x2 grid 10 apart does not fit
    write_map_saver(cells, tmp_path / "corridor.yaml")
    setup = prepare(Scenario().replace(map={"path": str(tmp_path / "corridor.yaml")}))
    assert len(setup.starts) == 5  # prepare() checked clearance, spacing and connectivity


def test_the_default_pack_passes_over_speckle_the_cell_raster_misses(tmp_path):
    # At scale 0.5 a single-pixel obstacle covers no cell centre, so the raster's clearance
    # ignores it; the 64 candidates nearest the room's centre all lie among the speckle, and
    # the formation must look further (it raised "no room for 3 robots" before).
    cells = np.full((100, 100), OCCUPIED, np.uint8)
    cells[2:98, 2:98] = FREE
    cells[24:96:6, 4:96:6] = OCCUPIED  # speckle everywhere but a clean band along the bottom wall
    write_map_saver(cells, tmp_path / "speckle.yaml")
    scenario = Scenario().replace(map={"path": str(tmp_path / "speckle.yaml"), "scale": 0.5}, pack={"count": 3})
    setup = prepare(scenario)
    assert np.all(setup.world.clearance(setup.starts) >= scenario.pack.radius)
    assert np.all(setup.starts[:, 1] < 12)  # in the clean band


def test_every_loader_reads_the_same_office(tmp_path):
    cells = office_cells(80, 64, margin=0)
    write_map_saver(cells, tmp_path / "office.yaml")
    pixels = np.where(cells == FREE, 255, 0).astype(np.uint8)[::-1]
    Image.fromarray(pixels).save(tmp_path / "office.png")
    assert set(LOADERS) >= {".yaml", ".pgm", ".png", ".json"}
    for name in ("office.yaml", "office.png"):
        np.testing.assert_array_equal(load_raster(tmp_path / name, WorldConfig()).cells, cells)


def _two_rooms(door: int) -> np.ndarray:
    """``(60, 200)`` states: two 96-pixel rooms, 2-pixel walls, joined by a ``door``-pixel doorway."""
    cells = np.full((60, 200), OCCUPIED, np.uint8)
    cells[2:58, 2:198] = FREE
    cells[2:58, 99:101] = OCCUPIED
    cells[30 - door // 2 : 30 - door // 2 + door, 99:101] = FREE
    return cells


def test_a_scale_that_closes_the_doorways_to_the_footprint_is_warned_of(tmp_path, caplog):
    # 16 pixels (0.8 m at 0.05 m) are 8 map units at scale 0.5: radius 2 + clearance 1 + the
    # planner's outline tolerance 1 leave the robot centres no room in the doorway (the run ends
    # with "no reachable frontier" in the first room); at scale 1 the doorway is 16 units wide.
    write_map_saver(_two_rooms(16), tmp_path / "rooms.yaml")
    narrow = prepare(Scenario().replace(map={"path": str(tmp_path / "rooms.yaml"), "scale": 0.5}, pack={"count": 3}))
    assert narrow.footprint_share is not None and narrow.footprint_share < 0.9
    assert "[map] scale = 0.5: passages narrower than about 8 map units (16 pixels)" in caplog.text
    caplog.clear()
    wide = prepare(Scenario().replace(map={"path": str(tmp_path / "rooms.yaml"), "scale": 1.0}, pack={"count": 3}))
    assert wide.footprint_share == 1.0 and "passages narrower" not in caplog.text
    generated = prepare(Scenario())
    assert generated.footprint_share is None


def test_despeckle_opens_a_doorway_single_pixel_noise_closed(tmp_path, caplog):
    cells = _two_rooms(16)
    cells[30, 99] = OCCUPIED  # one speck in the doorway: the footprint's keep-off closes both halves
    write_map_saver(cells, tmp_path / "rooms.yaml")
    noisy = prepare(Scenario().replace(map={"path": str(tmp_path / "rooms.yaml")}, pack={"count": 3}))
    clean = prepare(Scenario().replace(map={"path": str(tmp_path / "rooms.yaml"), "despeckle": 1}, pack={"count": 3}))
    assert noisy.footprint_share is not None and noisy.footprint_share < 0.9 and clean.footprint_share == 1.0
    assert "raise [map] scale, or set [map] despeckle if specks block them" in caplog.text  # the noisy one
    assert len(clean.world.obstacles) == len(noisy.world.obstacles) - 1
    with pytest.raises(ScenarioError, match=r"despeckle=-1: an integer from 0 to 10000"):
        Scenario().replace(map={"despeckle": -1})
