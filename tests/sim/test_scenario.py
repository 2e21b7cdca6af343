"""Scenario files: defaults, unknown keys, and one clear line for every bad value."""

import subprocess
import sys
from pathlib import Path

import pytest

from sim.scenario import SCENARIO_DIR, Scenario, ScenarioError, load_scenario, parse_scenario
from sim.setup import prepare


def _load(tmp_path: Path, text: str) -> Scenario:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return load_scenario(path)


def test_shipped_default_equals_the_built_in_default():
    import dataclasses

    shipped = load_scenario(SCENARIO_DIR / "paper-sparse.toml")
    assert dataclasses.replace(shipped, expect=Scenario().expect) == Scenario()
    assert shipped.expect.coverage == 0.9


def test_resolved_scenario_round_trips_through_toml():
    import tomllib

    scenario = load_scenario("paper-dense")
    assert parse_scenario(tomllib.loads(scenario.to_toml())) == scenario


def test_every_shipped_scenario_prepares():
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        setup = prepare(load_scenario(path), str(path))
        assert len(setup.starts) == setup.scenario.pack.count


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[comm]\nrange = 0\n", r"\[comm\] range=0: a number in \(0, 1e\+06\]"),
        ("[sensing]\nrange = -5\n", r"\[sensing\] range=-5: a number in \(0, 1e\+06\]"),
        ("[pack]\ncount = 0\n", r"\[pack\] count=0: an integer from 1 to 256"),
        ("[pack]\ncount = 2.5\n", r"\[pack\] count = 2.5: expected an integer"),
        ("[pack]\nradius = 'big'\n", r"\[pack\] radius = 'big': expected a finite number"),
        ("[map]\ngenerator = 'forest'\n", r"\[map\] generator='forest': one of sparse, dense"),
        ("[comm]\nrnage = 30\n", r"\[comm\]: unknown key 'rnage'; did you mean 'range'\?"),
        ("[pakc]\ncount = 3\n", r"unknown key 'pakc'; did you mean 'pack'\?"),
        ("[planner]\nmargin = 1.5\n", r"\[planner\] margin=1.5"),
        ("[run]\nphysics_dt = -1\n", r"\[run\] physics_dt=-1: seconds from 0.001 to 1"),
        ("[pack]\ncount = 2\nstarts = [[1, 2]]\n", r"\[pack\] starts='1 positions': exactly count=2"),
    ],
)
def test_bad_values_name_key_and_value(tmp_path, text, message):
    with pytest.raises(ScenarioError, match=message) as caught:
        _load(tmp_path, text)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[pack]\ncount = 2\nstarts = [[600, 40], [40, 50]]\n",
         r"starts\[0\] = \[600, 40\]: robot leaves the 512x512 map"),
        (
            "[map]\npolygons = [[[100, 100], [140, 100], [140, 140], [100, 140]]]\n"
            "[pack]\ncount = 2\nstarts = [[120, 120], [40, 50]]\n",
            r"starts\[0\] = \[120, 120\]: robot overlaps an obstacle",
        ),
        ("[pack]\ncount = 2\nstarts = [[40, 40], [41, 40]]\n", r"starts\[0\] and \[1\]: robots overlap"),
        ("[pack]\ncount = 2\nstarts = [[40, 40], [100, 40]]\n",
         r"starting pack is not connected under \[comm\] range = 35"),
        ("[map]\npolygons = [[[10, 10], [50, 50], [50, 10], [10, 50]]]\n",
         r"\[map\] polygons: obstacle 0: invalid polygon"),
    ],
)
def test_bad_starts_and_obstacles(tmp_path, text, message):
    scenario = _load(tmp_path, text)
    with pytest.raises(ScenarioError, match=message):
        prepare(scenario, "bad.toml")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "packexplore.cli", *args], capture_output=True, text=True, timeout=120)


def test_cli_check_accepts_the_default_scenario():
    result = _cli("check", str(SCENARIO_DIR / "paper-sparse.toml"))
    assert result.returncode == 0, result.stderr
    assert 'name = "paper-sparse"' in result.stdout


def test_cli_check_rejects_a_bad_scenario_in_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[comm]\nrange = -1\n")
    result = _cli("check", str(path))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "[comm] range=-1: a number in (0, 1e+06]" in result.stderr


def test_cli_rejects_a_missing_file_and_a_bad_flag():
    for args in (("check", "no/such.toml"), ("check",), ("frobnicate",)):
        result = _cli(*args)
        assert result.returncode == 2
        assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr


def test_cli_map_writes_a_png(tmp_path):
    out = tmp_path / "map.png"
    result = _cli("map", "paper-sparse", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_comm_model_disc_is_accepted_and_leaves_the_resolved_scenario_as_before():
    """``[comm] model = "disc"`` is the default: the resolved text (hence the recording id
    and a sweep's ``scenario_hash``) is the same with the key as without it."""
    explicit = parse_scenario({"comm": {"model": "disc", "range": 30.0}})
    implicit = parse_scenario({"comm": {"range": 30.0}})
    assert explicit == implicit and explicit.comm.model == "disc"
    assert explicit.to_toml() == implicit.to_toml()
    assert "model" not in explicit.to_dict()["comm"]
    assert parse_scenario(explicit.to_dict()) == explicit


def test_an_unknown_comm_model_is_refused_naming_key_value_and_the_accepted_ones():
    with pytest.raises(ScenarioError, match=r"\[comm\] model='walls': one of disc, line-of-sight, path-loss"):
        parse_scenario({"comm": {"model": "walls"}}, "x.toml")


def test_the_radio_keys_round_trip_and_their_defaults_leave_the_resolved_scenario_as_before():
    radio = {"model": "path-loss", "monitor_model": "line-of-sight", "exponent": 3.0, "wall_loss_db": 12.0,
             "thickness_loss_db": 4.0, "threshold_db": -3.0}  # fmt: skip
    scenario = parse_scenario({"comm": radio})
    assert parse_scenario(scenario.to_dict()) == scenario
    assert scenario.comm.radio.exponent == 3.0 and scenario.comm.monitored == "line-of-sight"
    defaults = {"exponent": 2.5, "wall_loss_db": 20.0, "thickness_loss_db": 10.0, "threshold_db": 0.0}
    assert parse_scenario({"comm": defaults}).to_toml() == parse_scenario({}).to_toml()
