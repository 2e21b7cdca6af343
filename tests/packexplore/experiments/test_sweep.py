"""Sweeps: rows, resuming after a kill, failed runs, Parquet, and Ray against the pool."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from packexplore.executors import make_executor
from packexplore.experiments import Grid, grid_from_dict, parse_list
from packexplore.sweep import COLUMNS, DETERMINISTIC_COLUMNS, ResultsTable, read_rows, sweep
from sim.scenario import ScenarioError

ROOT = Path(__file__).resolve().parents[3]

TINY = """
name = "tiny"
[map]
generator = "sparse"
width = 80
height = 80
obstacles = 3
[run]
max_iterations = 6
"""


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    return path


def _grid(tiny: Path, **changes: object) -> Grid:
    values = {"planners": ["pack", "population"], "maps": [str(tiny)], "robots": [2, 3], "rc": [35.0],
              "seeds": [0], "max_iterations": {"population": 8}}  # fmt: skip
    values.update(changes)
    return grid_from_dict(values)


OK_ROW = {"planner": "pack", "scenario": "s", "robots": 2, "rc": 35.0, "seed": 0, "status": "ok", "iterations": 3,
          "coverage_final": 0.5, "connectivity_violations": 0, "wall_s": 1.0}  # fmt: skip


def _by_key(rows: list[dict]) -> dict[str, dict]:
    return {row["key"]: {column: row[column] for column in DETERMINISTIC_COLUMNS} for row in rows}


def test_a_sweep_writes_one_row_per_run_and_a_rerun_runs_nothing(tiny, tmp_path):
    grid = _grid(tiny)
    out = tmp_path / "results.csv"
    report = sweep([grid], out, make_executor("serial"), quiet=True)
    assert (report.total, report.ran, report.failed) == (4, 4, 0)
    rows = read_rows(out)
    assert sorted(row["key"] for row in rows) == sorted(str(key) for key in grid.keys())
    assert all(row["status"] == "ok" for row in rows)
    population = [row for row in rows if row["planner"] == "population"]
    assert all(row["stalls"] is not None and row["max_iterations"] == 8 for row in population)
    assert all(isinstance(row["coverage_trace"], list) and row["coverage_trace"] for row in rows)
    # the sim time after every iteration, from 0 s at the start (for coverage over time)
    assert all(len(row["time_trace"]) == len(row["coverage_trace"]) and row["time_trace"][0] == 0.0 for row in rows)
    assert all(row["time_trace"] == sorted(row["time_trace"]) and row["time_trace"][-1] > 0 for row in rows)
    assert all(row["time_trace"][-1] == pytest.approx(row["sim_time"], abs=1e-3) for row in rows)
    # the field's metrics ride along: a per-robot share for every robot, an overlap ratio
    assert all(len(row["coverage_per_robot"]) == row["robots"] and row["overlap_ratio"] >= 0 for row in rows)
    assert all((row["t90_s"] is None) == (row["it90"] is None) for row in rows)
    again = sweep([grid], out, make_executor("serial"), quiet=True)
    assert (again.skipped, again.ran) == (4, 0)
    assert len(read_rows(out)) == 4


def test_a_failing_run_is_a_failed_row_and_the_sweep_goes_on(tiny, tmp_path):
    grid = _grid(tiny, planners=["pack"], robots=[2, 200])  # 200 robots do not fit on an 80x80 map
    out = tmp_path / "results.csv"
    report = sweep([grid], out, make_executor("serial"), quiet=True)
    assert (report.ran, report.failed) == (2, 1)
    rows = {row["robots"]: row for row in read_rows(out)}
    assert rows[2]["status"] == "ok" and rows[2]["error"] is None
    assert rows[200]["status"] == "error"
    assert rows[200]["error"].startswith("ScenarioError:") and "leaves the" in rows[200]["error"]
    assert rows[200]["iterations"] is None
    retried = sweep([grid], out, make_executor("serial"), retry_errors=True, quiet=True)
    assert (retried.ran, retried.failed) == (1, 1)
    assert len(read_rows(out)) == 2


def test_parquet_holds_the_same_rows_as_csv(tiny, tmp_path):
    pytest.importorskip("pyarrow")
    grid = _grid(tiny, planners=["population"], robots=[2])
    sweep([grid], tmp_path / "r.csv", make_executor("serial"), quiet=True)
    sweep([grid], tmp_path / "r.parquet", make_executor("serial"), quiet=True)
    assert _by_key(read_rows(tmp_path / "r.csv")) == _by_key(read_rows(tmp_path / "r.parquet"))


def test_a_killed_sweep_resumes_without_repeating_or_missing_a_row(tiny, tmp_path):
    out = tmp_path / "results.csv"
    command = [sys.executable, "-m", "packexplore.cli", "sweep", "--maps", str(tiny), "--planners", "pack",
               "--robots", "2,3", "--seeds", "0-3", "--executor", "local", "--workers", "1", "--quiet",
               "--out", str(out)]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    process = subprocess.Popen(command, cwd=ROOT, env=env, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if out.exists() and out.read_text(encoding="utf-8").count("\n") >= 3:  # header + 2 rows
            break
        time.sleep(0.05)
    assert process.poll() is None, process.stderr.read().decode() if process.stderr else ""
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    partial = read_rows(out)
    assert 2 <= len(partial) < 8
    finished = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert finished.returncode == 0, finished.stderr
    assert "already done" in finished.stdout
    keys = [row["key"] for row in read_rows(out)]
    assert len(keys) == len(set(keys)) == 8
    assert {row["key"] for row in partial} <= set(keys)


def test_sigint_to_the_sweep_alone_stops_its_workers_and_keeps_the_rows(tiny, tmp_path):
    # kill -INT on the sweep (or Ctrl-C on one started in the background) reaches no worker
    out = tmp_path / "results.csv"
    command = [sys.executable, "-m", "packexplore.cli", "sweep", "--maps", str(tiny), "--planners", "pack",
               "--robots", "2,3", "--seeds", "0-20", "--max-iterations", "400", "--executor", "local",
               "--workers", "2", "--quiet", "--out", str(out)]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    process = subprocess.Popen(command, cwd=ROOT, env=env, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if out.exists() and out.read_text(encoding="utf-8").count("\n") >= 2:  # header + 1 row
            break
        time.sleep(0.05)
    assert process.poll() is None, process.stderr.read() if process.stderr else ""
    process.send_signal(signal.SIGINT)
    try:
        _, stderr = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        raise
    assert process.returncode == 130
    assert "interrupted" in stderr and "Traceback" not in stderr
    rows = read_rows(out)
    assert 1 <= len(rows) < 42 and all(row["status"] == "ok" for row in rows)


@pytest.mark.slow
def test_a_ray_sweep_gives_the_same_rows_as_the_local_pool(tiny, tmp_path):
    ray = pytest.importorskip("ray")
    grid = _grid(tiny, planners=["pack", "population", "frontier"], robots=[2])
    sweep([grid], tmp_path / "pool.csv", make_executor("local", workers=2), quiet=True)
    try:
        sweep([grid], tmp_path / "ray.csv", make_executor("ray", workers=2), quiet=True)
    finally:
        ray.shutdown()
    pool, on_ray = _by_key(read_rows(tmp_path / "pool.csv")), _by_key(read_rows(tmp_path / "ray.csv"))
    assert len(pool) == 3 and all(row["status"] == "ok" for row in pool.values())
    assert on_ray == pool


def test_a_table_of_another_layout_is_refused(tmp_path):
    path = tmp_path / "other.csv"
    path.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="not a sweep table"):
        ResultsTable(path)


def test_a_partial_last_line_is_dropped_on_restart(tmp_path):
    path = tmp_path / "r.csv"
    table = ResultsTable(path)
    table.append({**OK_ROW, "key": "a"})
    with path.open("a", encoding="utf-8") as file:
        file.write("b,pack,sc")  # killed mid-row
    before = path.read_bytes()
    reopened = ResultsTable(path)
    assert reopened.done_keys() == {"a"}
    assert path.read_bytes() == before  # reading never writes
    reopened.append({**OK_ROW, "key": "c"})  # the writer repairs, then appends
    assert ResultsTable(path).done_keys() == {"a", "c"}
    assert path.read_text(encoding="utf-8").count("\n") == 3 and "b,pack,sc" not in path.read_text()
    assert len(COLUMNS) == len(set(COLUMNS))


def test_grid_files_and_lists_are_checked():
    with pytest.raises(ScenarioError, match="unknown key 'robot'; did you mean 'robots'"):
        grid_from_dict({"robot": [2]}, "g.toml")
    with pytest.raises(ScenarioError, match=r"g.toml: rc = \[0\]: expected a non-empty list of finite numbers > 0"):
        grid_from_dict({"rc": [0]}, "g.toml")
    assert parse_list("0-3,7", int, "--seeds") == (0, 1, 2, 3, 7)
    with pytest.raises(ScenarioError, match="--robots 'two'"):
        parse_list("two", int, "--robots")


def test_the_comm_model_axis_runs_each_model_and_keys_the_default_as_before(tiny, tmp_path):
    plain = _grid(tiny, planners=["pack"], robots=[2])
    assert [str(key) for key in plain.keys()] == [f"pack|{tiny}|N2|rc35|s0"]  # no axis: the keys as before
    grid = _grid(tiny, planners=["pack"], robots=[2], comm_models=["disc", "line-of-sight"])
    base = f"pack|{tiny}|N2|rc35|s0"
    assert [str(key) for key in grid.keys()] == [f"{base}|disc", f"{base}|line-of-sight"]
    out = tmp_path / "results.csv"
    sweep([grid, plain], out, make_executor("serial"), quiet=True)
    rows = {row["key"]: row for row in read_rows(out)}
    assert all(row["status"] == "ok" for row in rows.values())
    assert [rows[str(key)]["comm_model"] for key in grid.keys()] == ["disc", "line-of-sight"]
    assert rows[f"pack|{tiny}|N2|rc35|s0"]["comm_model"] == "disc"  # the scenario's own
    # the disc named by the axis is the scenario's default: the same run, row for row
    named, own = rows[f"pack|{tiny}|N2|rc35|s0|disc"], rows[f"pack|{tiny}|N2|rc35|s0"]
    assert {c: named[c] for c in DETERMINISTIC_COLUMNS if c != "key"} == {
        c: own[c] for c in DETERMINISTIC_COLUMNS if c != "key"}
    with pytest.raises(ScenarioError, match=r"g.toml: comm_models = \['walls'\]: expected a list of comm models"):
        grid_from_dict({"comm_models": ["walls"]}, "g.toml")


@pytest.mark.parametrize("layout", ["METRICS_LAYOUT", "COMM_LAYOUT"])
def test_a_table_from_before_the_comm_model_or_time_trace_column_is_still_read(tmp_path, layout):
    import packexplore.results

    PREVIOUS_COLUMNS = getattr(packexplore.results, layout)
    path = tmp_path / "old.csv"
    values = {column: "" for column in PREVIOUS_COLUMNS} | {
        "key": "a", "planner": "pack", "scenario": "s", "robots": "2", "rc": "35.0", "seed": "0", "status": "ok",
        "iterations": "3", "coverage_final": "0.5", "connectivity_violations": "0", "wall_s": "1.0"}  # fmt: skip
    path.write_text(",".join(PREVIOUS_COLUMNS) + "\n" + ",".join(values[c] for c in PREVIOUS_COLUMNS) + "\n")
    rows = read_rows(path)
    assert rows[0]["key"] == "a" and rows[0]["comm_model"] is None and rows[0]["time_trace"] is None


def test_a_base_speed_axis_gives_one_key_and_scenario_per_speed():
    from packexplore.figures import base_speed_of
    from packexplore.sweep import run_task, task_key, task_scenario

    grid = grid_from_dict({"maps": ["convoy-sparse"], "seeds": [1], "base_speeds": [0, 2.5]})
    keys = grid.keys()
    assert [str(key) for key in keys] == [f"pack|convoy-sparse|N5|rc35|s1|base{v}" for v in ("0", "2.5")]
    scenarios = [task_scenario(run_task(key, grid)) for key in keys]
    assert [scenario.base.speed for scenario in scenarios] == [0.0, 2.5]
    assert task_key(run_task(keys[1], grid)) == keys[1]
    assert base_speed_of({"key": str(keys[1])}) == 2.5
    assert base_speed_of({"key": "pack|paper-sparse|N5|rc35|s0"}) is None
    assert str(Grid().keys()[0]) == "pack|paper-sparse|N5|rc35|s0"  # no axis: the keys read as before
    no_base = Grid(base_speeds=(2.0,))
    with pytest.raises(ScenarioError, match="base_speeds needs a scenario with a \\[base\\] route"):
        task_scenario(run_task(no_base.keys()[0], no_base))
    with pytest.raises(ScenarioError, match="base_speeds = \\[-1\\]: expected a non-empty list of speeds >= 0"):
        grid_from_dict({"base_speeds": [-1]})
