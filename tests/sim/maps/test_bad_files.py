"""Every bad map file gets one line naming the file, the value and what is accepted; never a traceback."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from sim.maps import OCCUPIED, write_map_saver
from sim.scenario import Scenario, ScenarioError, load_scenario
from sim.setup import prepare
from tests.sim.maps.mapfiles import asymmetric_cells, write_pgm, write_yaml


def _png(width: int, height: int, idat: bytes = b"") -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
    return b"\x89PNG\r\n\x1a\n" + header + chunk(b"IDAT", zlib.compress(idat)) + chunk(b"IEND", b"")


def _map_yaml(folder: Path, **keys: object) -> Path:
    write_map_saver(asymmetric_cells(), folder / "good.yaml")
    return write_yaml(folder / "map.yaml", "good.pgm", **keys)


def _file(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


BAD_FILES = {
    "missing image": (
        lambda d: write_yaml(d / "map.yaml", "nowhere.pgm"),
        r"map\.yaml: image = 'nowhere\.pgm': no such file \(.*nowhere\.pgm\)$",
    ),
    "wrong magic": (lambda d: _file(d, "map.pgm", b"GIF89a" + bytes(32)), r"map\.pgm: not a PGM or PNG image"),
    "text as image": (
        lambda d: (_file(d, "text.pgm", b"hello"), write_yaml(d / "map.yaml", "text.pgm"))[1],
        r"map\.yaml: image = 'text\.pgm': not a PGM or PNG image \(starts with b'hello'\)",
    ),
    "truncated pgm": (
        lambda d: _file(d, "map.pgm", b"P5\n400 300\n255\n" + bytes(100)),
        r"map\.pgm: corrupt or unreadable image \(image file is truncated",
    ),
    "corrupt pgm header": (
        lambda d: _file(d, "map.pgm", b"P5\nabc 3\n255\n"), r"map\.pgm: corrupt or unreadable image"
    ),
    "corrupt png": (lambda d: _file(d, "map.png", _png(64, 64)[:40]), r"map\.png: corrupt or unreadable image"),
    "absurd pgm": (
        lambda d: _file(d, "map.pgm", b"P5\n9000 9000\n255\n" + bytes(10)),
        r"map\.pgm: size 9000x9000: at most 8192x8192 = 67108864 pixels are accepted",
    ),
    "absurd png": (
        lambda d: _file(d, "map.png", _png(100000, 100000, bytes(100))),
        r"map\.png: image of 10000000000 pixels: at most 8192x8192",
    ),
    "16-bit pgm": (lambda d: _file(d, "map.pgm", b"P5\n2 2\n65535\n" + bytes(8)), r"pixel mode I: expected 8-bit"),
    "occupied_thresh > 1": (
        lambda d: _map_yaml(d, occupied_thresh=1.5), r"occupied_thresh = 1\.5: expected a fraction in \[0, 1\]"
    ),
    "free_thresh < 0": (
        lambda d: _map_yaml(d, free_thresh=-0.1), r"free_thresh = -0\.1: expected a fraction in \[0, 1\]"
    ),
    "free >= occupied": (
        lambda d: _map_yaml(d, free_thresh=0.7),
        r"map\.yaml: free_thresh = 0\.7: must be below occupied_thresh = 0\.65",
    ),
    "bad mode": (lambda d: _map_yaml(d, mode="fuzzy"), r"mode = 'fuzzy': expected one of trinary, scale, raw"),
    "bad resolution": (lambda d: _map_yaml(d, resolution=0), r"resolution = 0: expected metres per pixel > 0"),
    "misspelt key": (
        lambda d: _map_yaml(d, occupied_thres=0.6), r"unknown key 'occupied_thres'; did you mean 'occupied_thresh'\?"
    ),
    "bad negate": (lambda d: _map_yaml(d, negate=2), r"negate = 2: expected 0 or 1"),
    "bad origin": (lambda d: _map_yaml(d, origin="here"), r"origin = 'here': expected \[x, y, yaw\]"),
    "not yaml": (lambda d: _file(d, "map.yaml", b"image: [unclosed\n"), r"map\.yaml: not valid YAML at line"),
    "yaml list": (lambda d: _file(d, "map.yaml", b"- 1\n- 2\n"), r"map\.yaml: expected a mapping of image, resolution"),
    "no free cell": (
        lambda d: write_pgm(d / "map.pgm", np.zeros((20, 20), np.uint8)),
        r"map\.pgm: no free cell; the map needs somewhere to explore",
    ),
    "houseexpo not json": (lambda d: _file(d, "map.json", b"{verts: "), r"map\.json: not valid JSON \(line 1"),
    "houseexpo no verts": (lambda d: _file(d, "map.json", b'{"id": "x"}'), r"map\.json: expected a HouseExpo object"),
    "houseexpo bad vertex": (
        lambda d: _file(d, "map.json", json.dumps({"verts": [[0, 0], [1, 0], ["a", 1]]}).encode()),
        r"map\.json: verts\[2\] = \['a', 1\]: expected \[x, y\] in metres",
    ),
}


@pytest.mark.parametrize("case", BAD_FILES, ids=list(BAD_FILES))
def test_every_bad_file_gives_its_one_line_message(tmp_path, case):
    make, message = BAD_FILES[case]
    path = make(tmp_path)
    with pytest.raises(ScenarioError, match=message) as caught:
        prepare(Scenario().replace(map={"path": str(path)}))
    assert "\n" not in str(caught.value)


def test_a_missing_map_file_names_the_key(tmp_path):
    with pytest.raises(ScenarioError, match=r"\[map\] path = '.*gone\.yaml': no such file"):
        prepare(Scenario().replace(map={"path": str(tmp_path / "gone.yaml")}))


def test_an_unknown_suffix_is_refused_when_the_scenario_is_read(tmp_path):
    with pytest.raises(ScenarioError, match=r"\[map\] path='map\.bmp': a map file ending in \.yaml, \.yml"):
        Scenario().replace(map={"path": "map.bmp"})


def test_start_positions_in_occupied_cells_are_refused(tmp_path):
    path = write_map_saver(asymmetric_cells(), tmp_path / "asym.yaml").with_suffix(".yaml")
    scenario = Scenario().replace(map={"path": str(path)}, pack={"count": 2, "starts": [[6.5, 25.5], [15, 15]]})
    message = r"\[pack\] starts\[0\] = \[6\.5, 25\.5\]: robot overlaps an obstacle \(occupied cell\)"
    with pytest.raises(ScenarioError, match=message):
        prepare(scenario)
    scenario = Scenario().replace(map={"path": str(path), "start": [7, 25]})
    with pytest.raises(ScenarioError, match=r"\[map\] start = \[7, 25\]: an occupied cell; give a free point"):
        prepare(scenario)


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "packexplore.cli", *args], capture_output=True, text=True, timeout=60)


def test_the_cli_reports_a_bad_map_in_one_line_and_exits_2(tmp_path):
    write_yaml(tmp_path / "office.yaml", "office.pgm", free_thresh=0.9)
    (tmp_path / "scenario.toml").write_text('[map]\npath = "office.yaml"\n')  # relative to the scenario file
    result = _cli("check", str(tmp_path / "scenario.toml"))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert result.stderr.startswith(f"packexplore: error: {tmp_path / 'office.yaml'}: free_thresh = 0.9: must be below")


def test_a_scenario_map_path_is_relative_to_the_scenario_file(tmp_path):
    folder = tmp_path / "maps"
    folder.mkdir()
    cells = asymmetric_cells()
    cells[5:10, 20:30] = OCCUPIED
    write_map_saver(cells, folder / "asym.yaml")
    (tmp_path / "scenario.toml").write_text('[map]\npath = "maps/asym.yaml"\n[pack]\ncount = 3\n')
    setup = prepare(load_scenario(tmp_path / "scenario.toml"), str(tmp_path / "scenario.toml"))
    assert (setup.world.width, setup.world.height) == (40, 30)
    assert setup.world.occupied_mask[5:10, 20:30].all() and not setup.world.occupied_mask[12, 12]


def test_a_key_map_server_ignores_is_ignored_with_a_warning(tmp_path, caplog):
    """map_server reads the keys it knows; a file another tool wrote (``frame_id``) must load."""
    setup = prepare(Scenario().replace(map={"path": str(_map_yaml(tmp_path, frame_id="map"))}))
    assert setup.world.width > 0
    assert "key 'frame_id' ignored" in caplog.text
