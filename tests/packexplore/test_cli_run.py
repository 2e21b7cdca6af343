"""``packexplore run``: bad input, the summary file, and Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.sim.rrd import robot_positions, rrd


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "packexplore.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("run", "no/such/file.toml"), "no such file"),
        (("run", "--robots", "0"), "--robots 0: expected an integer >= 1"),
        (("run", "--rc", "-1"), "--rc -1: expected a finite number > 0"),
        (("run", "--rs", "abc"), "--rs 'abc': expected a finite number > 0"),
        (("run", "--planner", "teleport"), "[run] planner = 'teleport'"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, message):
    result = _cli(*args, "--no-record", "--quiet")
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert message in result.stderr


def test_summary_json_has_the_documented_fields(tmp_path):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text('name = "tiny"\n[run]\nmax_iterations = 3\n')
    out = tmp_path / "s.json"
    result = _cli("run", str(scenario), "--no-record", "--quiet", "--summary", str(out))
    assert result.returncode == 0, result.stderr
    summary = json.loads(out.read_text())
    expected = {
        "scenario", "planner", "robots", "rc", "rs", "robot_radius", "seed", "iterations",
        "iterations_to_coverage", "coverage_final", "sim_time", "path_length_total", "path_length_per_robot",
        "connectivity_violations", "min_link_margin", "collisions", "halts", "nlp", "swath_bound_s", "swath_ratio",
        "t90_s", "t_total_s", "path_length_90", "coverage_per_robot", "overlap_ratio", "coverage_std",
        "wall_s", "termination", "comm_model",
    }  # fmt: skip
    assert set(summary) == expected
    assert summary["comm_model"] == {"name": "disc", "monitor": "disc", "margin_unit": "map units"}
    assert set(summary["iterations_to_coverage"]) == {"0.5", "0.8", "0.9", "0.99"}
    assert set(summary["nlp"]) == {"solves", "failures", "fallbacks", "median_ms"}
    assert summary["scenario"] == "tiny" and summary["iterations"] == 3
    assert summary["termination"] == "max iterations"
    assert summary["swath_bound_s"] > 0 and summary["swath_ratio"] is None  # 90 % not reached


def test_run_prints_the_view_command(tmp_path):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text('name = "tiny"\n[run]\nmax_iterations = 2\n')
    out = tmp_path / "tiny.rrd"
    result = _cli("run", str(scenario), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert f"rerun {out}" in result.stdout
    assert rrd("verify", str(out)).returncode == 0


@pytest.mark.slow
def test_sigint_leaves_a_verifiable_recording_up_to_the_interrupt(tmp_path):
    out = tmp_path / "interrupted.rrd"
    partial = tmp_path / "interrupted.partial.rrd"  # the stream, renamed to `out` when it is closed
    process = subprocess.Popen(
        [sys.executable, "-m", "packexplore.cli", "run", "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not partial.exists() or partial.stat().st_size < 200_000):
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "interrupted at iteration" in stderr and "Traceback" not in stderr
    # our message is the last line; ipopt may print one warning of its own before it
    assert stderr.strip().splitlines()[-1].startswith("packexplore: interrupted at iteration")
    assert not partial.exists()
    assert rrd("verify", str(out)).returncode == 0
    positions = robot_positions(out)
    assert len(positions) > 10
    assert sorted(positions) == list(range(len(positions)))  # every step up to the interrupt


def test_picture_renders_a_recording(tmp_path):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text('name = "tiny"\n[run]\nmax_iterations = 2\n')
    recording = tmp_path / "tiny.rrd"
    assert _cli("run", str(scenario), "--out", str(recording), "--quiet").returncode == 0
    out = tmp_path / "run.png"
    result = _cli("picture", str(recording), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    vector = tmp_path / "run.svg"
    assert _cli("picture", str(recording), "--out", str(vector)).returncode == 0
    text = vector.read_text(encoding="utf-8")
    assert text.startswith("<?xml")
    from packexplore.render import _title
    from sim.recording_io import read_recording

    run = read_recording(recording)
    assert run.iterations == 2 and 0 < run.coverage < 1
    # the title names the scenario, N, R_c, R_s and the coverage reached
    assert _title(run).startswith("tiny: N = 5, R_c = 35, R_s = 20 map units\ncoverage ")
    missing = _cli("picture", str(tmp_path / "none.rrd"))
    assert missing.returncode == 2 and "no such file" in missing.stderr and missing.stderr.count("\n") == 1


@pytest.mark.slow
def test_a_killed_run_leaves_a_readable_recording_of_every_flushed_step(tmp_path):
    from sim.recording_io import read_recording

    out = tmp_path / "killed.rrd"
    out.write_bytes(b"an earlier recording")
    partial = tmp_path / "killed.partial.rrd"
    process = subprocess.Popen([sys.executable, "-m", "packexplore.cli", "run", "--out", str(out), "--quiet"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not partial.exists() or partial.stat().st_size < 500_000):
        time.sleep(0.2)
    process.kill()
    process.wait(timeout=30)
    assert out.read_bytes() == b"an earlier recording"  # replaced only by a closed recording
    run = read_recording(partial)  # no footer, so `rrd verify` refuses it, but it streams
    assert len(run.steps) > 10
    assert (run.steps == range(len(run.steps))).all()
    assert run.belief is not None and run.config_toml
