"""The independent recording check (``python -m bench verify``): it finds what it should, and a
recorded run with a moving base and a scripted fault passes it, in agreement with its summary."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("bench_verify", ROOT / "bench" / "verify.py")
assert _spec is not None and _spec.loader is not None
verify = importlib.util.module_from_spec(_spec)  # bench/ is run with python -m, not installed
sys.modules["bench_verify"] = verify  # dataclasses look their module up
_spec.loader.exec_module(verify)
Links, Recording, check = verify.Links, verify.Recording, verify.check
MODELS = ("disc", "line-of-sight", "path-loss", "path-loss-thickness")
WALL = shapely.Polygon([(48, 0), (52, 0), (52, 100), (48, 100)])


def _recording(robots: list[list[list[float]]], events: list[tuple[int, str]] = (), **comm: object) -> Recording:
    return Recording({"comm": {"range": 35.0, **comm}, "run": {"physics_dt": 0.05}}, [WALL],
                     np.arange(len(robots)), np.asarray(robots, dtype=np.float64), 2.0, None, list(events))  # fmt: skip


@pytest.mark.parametrize(
    ("p", "q", "expected"),
    [
        # a 30-unit link across the 4-unit wall: the disc links it, the wall-aware models do not
        ((35.0, 50.0), (65.0, 50.0), {"disc": True, "line-of-sight": False, "path-loss": False,
                                      "path-loss-thickness": False}),
        # clear of the wall: every model links it at 30 < R_c
        ((10.0, 50.0), (40.0, 50.0), dict.fromkeys(MODELS, True)),
        # beyond R_c in free space: none does
        ((0.0, 10.0), (40.0, 10.0), dict.fromkeys(MODELS, False)),
    ],
)  # fmt: skip
def test_links_follow_each_models_definition(p, q, expected):
    links = Links([WALL], {"range": 35.0})
    for model, linked in expected.items():
        assert links.linked(model, np.asarray(p), np.asarray(q), 35.0) is linked, model


def test_a_short_link_through_a_wall_holds_under_path_loss_only_with_a_lower_threshold():
    links = Links([WALL], {"range": 35.0, "threshold_db": -30.0})
    # SS = -25 log10(10/35) - 20 = -6.4 dB >= -30: one wall is paid for by the shorter distance
    assert links.linked("path-loss", np.array([45.0, 50.0]), np.array([55.0, 50.0]), 35.0)
    assert not links.linked("line-of-sight", np.array([45.0, 50.0]), np.array([55.0, 50.0]), 35.0)


def test_a_split_across_a_wall_is_counted_and_an_event_window_is_counted_apart():
    across = [[35.0, 50.0], [65.0, 50.0]]  # linked under the disc only
    apart = [[10.0, 50.0], [46.0, 10.0]]  # 53 apart: split under every model
    together = [[10.0, 50.0], [30.0, 50.0]]
    recording = _recording([together, across, across, together])
    assert check(recording, "disc").disconnected == 0
    verdict = check(recording, "line-of-sight")
    assert (verdict.disconnected, verdict.first) == (2, 1)
    # a range drop to 30 fired at step 1 splits a 32-unit pair (that step was judged at 35);
    # step 2 is inside the window, and the pair rejoins at step 3, 0.1 s after the event
    mid = [[10.0, 50.0], [42.0, 50.0]]
    faulted = _recording([together, mid, mid, together], events=[(1, "event comm_range 30 (t=0.05 s): ...")])
    verdict = check(faulted, "disc")
    assert (verdict.disconnected, verdict.split_in_windows, verdict.reconnect_s) == (0, 1, [0.1])
    # without the event the same split is a violation; an event whose network holds closes at once
    assert check(_recording([together, mid, apart, together]), "disc").disconnected == 1
    held = check(_recording([together, together, apart], events=[(1, "event comm_range 30 (t=0.05 s): ...")]), "disc")
    assert (held.reconnect_s, held.disconnected) == ([0.0], 1)


@pytest.mark.slow
@pytest.mark.parametrize(
    "when",
    [
        "at_iteration = 2",
        # Found by this check: a robot that failed mid-move while the network still held closed
        # its window at once, but the move in progress (planned with the robot as a relay) went
        # on and split the pack 17 steps later. The pack now halts when an event fires mid-move.
        "at = 2.0",
    ],
)  # fmt: skip
def test_a_recorded_run_with_a_moving_base_and_a_failure_passes_and_agrees_with_its_summary(tmp_path, when):
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        'name = "verify"\n[map]\nwidth = 128\nheight = 128\nobstacles = 4\n[pack]\ncount = 4\n'
        "[run]\nmax_iterations = 6\n[base]\nroute = [[40.0, 40.0], [100.0, 40.0]]\nspeed = 2.0\n"
        f"[[events]]\nkind = 'robot_failure'\nrobot = 1\n{when}\n",
        encoding="utf-8",
    )
    recording, summary = tmp_path / "run.rrd", tmp_path / "run.json"
    done = subprocess.run([sys.executable, "-m", "packexplore.cli", "run", str(scenario), "--out", str(recording),
                           "--summary", str(summary), "--quiet"], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    checked = subprocess.run([sys.executable, "-m", "bench", "verify", str(recording), "--summary", str(summary)],
                             cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "+ base" in checked.stdout and "1 events" in checked.stdout
    assert "agrees with the check under disc" in checked.stdout
    data = json.loads(summary.read_text(encoding="utf-8"))
    assert data["connectivity_violations"] == 0
