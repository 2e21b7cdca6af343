"""``packexplore sweep``: many runs, one row each, resumable, on a pool or on Ray.

Each row is one :class:`~packexplore.experiments.RunKey` with the run's
:class:`~sim.summary.Summary` flattened (``nlp.median_ms`` -> ``nlp_median_ms``,
``iterations_to_coverage`` -> ``it50``, ``it80``, ``it90``, ``it99``; the field's metrics
``t90_s``, ``t_total_s``, ``path_length_90``, ``overlap_ratio``, ``coverage_std`` and the
list ``coverage_per_robot``), plus ``status`` (``ok`` / ``error``), ``error`` (one line),
``max_iterations``, ``stalls`` (planners that count them: population) and
``coverage_trace`` (a list: the coverage after every iteration, for Fig. 6) and
``time_trace`` (the sim time then [s], for coverage over time).

Rows are appended, and synced, as runs finish; a restart skips every key already in
the table, so a killed sweep resumes where it stopped. A run that raises is a row with
``status = error``; ``--retry-errors`` drops those rows and runs them again.

**Parameters.** Each row also carries what it was run with: ``coverage_target``,
``wall_limit``, ``max_iterations`` and ``scenario_hash`` (the first 16 hex digits of
the SHA-256 of the resolved scenario's TOML, which holds the map, N, R_c, seed and
every limit). A resume whose grid would run a key with other parameters than its
row is refused, naming the key and the parameter; it never reuses the old row.

**Safety.** The whole grid is built and validated (:func:`plan_tasks`) before the
first run. How the table is read and written safely: :mod:`packexplore.results`.

Everything but ``wall_s`` and ``nlp_median_ms`` is a function of the key alone, so the
same sweep on the pool and on Ray gives the same rows (``DETERMINISTIC_COLUMNS``).
A run cut by the grid's wall limit (termination ``wall limit``) is the exception.
"""

from __future__ import annotations

import hashlib
import math
import sys
import time
import traceback
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from core.log import get_logger
from packexplore.executors import Executor
from packexplore.experiments import Grid, RunKey
from packexplore.results import (  # noqa: F401  (the table's names, re-exported for callers of packexplore.sweep)
    COLUMNS,
    DETERMINISTIC_COLUMNS,
    KEY_COLUMNS,
    LEGACY_LAYOUTS,
    LEVEL_COLUMNS,
    METRIC_COLUMNS,
    SUMMARY_COLUMNS,
    ResultsTable,
    read_results,
    read_rows,
)
from sim import interrupt
from sim.scenario import Scenario, ScenarioError

WALL_LIMIT = "wall limit"
MAX_RUNS = 1_000_000
"""Most runs one sweep may hold (each key's scenario is built before the first run)."""

log = get_logger(__name__)


class _WallLimit(Exception):
    """The run used up its wall-clock budget."""


# ---- one run (the function every executor maps) ----


def run_task(key: RunKey, grid: Grid) -> dict[str, Any]:
    """What ``run_one`` needs for ``key`` of ``grid``: plain, picklable data."""
    return {
        **asdict(key),
        "coverage_target": grid.coverage_target,
        "max_iterations": grid.max_iterations.get(key.planner),
        "wall_limit": grid.wall_limit,
    }


def task_key(task: dict[str, Any]) -> RunKey:
    """The key a task runs."""
    return RunKey(task["planner"], task["scenario"], task["robots"], task["rc"], task["seed"], task.get("comm_model"),
                  task.get("base_speed"))  # fmt: skip


def task_scenario(task: dict[str, Any], base: Scenario | None = None) -> Scenario:
    """The resolved scenario of one task (``base``: its map's scenario, already loaded)."""
    from sim.scenario import load_scenario

    key = task_key(task)
    run: dict[str, Any] = {"planner": key.planner, "seed": key.seed, "coverage_target": task["coverage_target"]}
    if task.get("max_iterations") is not None:
        run["max_iterations"] = task["max_iterations"]
    base = base if base is not None else load_scenario(key.scenario)
    comm: dict[str, Any] = {"range": key.rc} if key.comm_model is None else {"range": key.rc, "model": key.comm_model}
    if key.base_speed is None:
        return base.replace(source=str(key), pack={"count": key.robots}, comm=comm, map={"seed": key.seed},
                            run=run)  # fmt: skip
    if not base.base.present:
        raise ScenarioError(f"{key}: base_speeds needs a scenario with a [base] route; {key.scenario} has none")
    return base.replace(source=str(key), pack={"count": key.robots}, comm=comm, map={"seed": key.seed},
                        run=run, base={"speed": key.base_speed})  # fmt: skip


def scenario_hash(scenario: Scenario) -> str:
    """16 hex digits of the SHA-256 of the resolved scenario's TOML."""
    return hashlib.sha256(scenario.to_toml().encode("utf-8")).hexdigest()[:16]


def plan_tasks(grids: Iterable[Grid]) -> dict[str, dict[str, Any]]:
    """Every run of ``grids`` by key, each scenario built and validated: a bad grid fails here, not row by row."""
    from sim.maps.raster import missing_or_special
    from sim.scenario import load_scenario
    from sim.setup import map_file

    tasks: dict[str, dict[str, Any]] = {}
    bases: dict[str, Scenario] = {}
    grids = list(grids)
    count = sum(math.prod(map(len, (g.planners, g.maps, g.robots, g.rc, g.seeds, g.comm_models or (None,),
                                    g.base_speeds))) for g in grids)  # fmt: skip
    if count > MAX_RUNS:
        raise ScenarioError(f"sweep: {count} runs in the grid; at most {MAX_RUNS} are accepted")
    for grid in grids:
        for key in grid.keys():
            if str(key) in tasks:
                continue
            task = run_task(key, grid)
            if key.scenario not in bases:
                bases[key.scenario] = load_scenario(key.scenario)
                world = bases[key.scenario].world
                path = map_file(world, key.scenario) if world.path is not None else None
                if path is not None and not path.is_file():
                    raise ScenarioError(f"{key.scenario}: [map] path = {world.path!r}: {missing_or_special(path)}")
            task["scenario_hash"] = scenario_hash(task_scenario(task, bases[key.scenario]))
            tasks[str(key)] = task
    return tasks


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one key; return its row. Never raises: a failure is a row with ``status = error``."""
    key = task_key(task)
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(asdict(key), key=str(key), max_iterations=task.get("max_iterations"),
               coverage_target=task["coverage_target"], wall_limit=task.get("wall_limit") or 0.0,
               scenario_hash=task.get("scenario_hash"))  # fmt: skip
    try:
        row.update(_run(key, task))
        row["status"] = "ok"
    except Exception as error:  # a crashed run is data: record it and let the sweep go on
        frame = traceback.extract_tb(error.__traceback__)[-1] if error.__traceback__ else None
        where = f" ({Path(frame.filename).name}:{frame.lineno})" if frame else ""
        row.update(status="error", error=f"{type(error).__name__}: {error}{where}".replace("\n", " "))
    return row


def _run(key: RunKey, task: dict[str, Any]) -> dict[str, Any]:
    import planner.baselines  # noqa: F401  (registers the baselines)
    from sim.loop import Episode, Progress
    from sim.setup import prepare

    scenario = task_scenario(task)
    if task.get("scenario_hash") not in (None, scenario_hash(scenario)):
        raise ScenarioError(f"{key.scenario}: the scenario file changed while the sweep ran")
    trace: list[float] = []
    times: list[float] = []
    limit = float(task.get("wall_limit") or 0.0)
    began = time.perf_counter()

    def note(progress: Progress) -> None:
        trace.append(round(progress.coverage, 4))
        times.append(round(progress.sim_time, 3))
        if limit and time.perf_counter() - began > limit:
            raise _WallLimit

    episode = Episode(prepare(scenario, str(key)), on_progress=note)
    try:
        summary = episode.run()
    except _WallLimit:
        summary = episode.summary
        summary.termination = WALL_LIMIT
    data = summary.to_dict()
    row = {name: data[name] for name in (*SUMMARY_COLUMNS, *METRIC_COLUMNS) if name in data}
    row.update({LEVEL_COLUMNS[level]: value for level, value in data["iterations_to_coverage"].items()})
    row.update({f"nlp_{name}": value for name, value in data["nlp"].items()})
    row["path_length_per_robot"] = [round(length, 3) for length in data["path_length_per_robot"]]
    row["coverage_trace"] = trace
    row["time_trace"] = times
    row["comm_model"] = data["comm_model"]["name"]  # the model run, also when the key names none
    stalls = getattr(episode.planner, "stalls", None)
    row["stalls"] = int(stalls) if stalls is not None else None
    return row


# ---- the sweep ----


@dataclass(frozen=True)
class SweepReport:
    """What a sweep did: runs in the grids, already done, run now, failed now."""

    total: int
    skipped: int
    ran: int
    failed: int


RESUME_PARAMETERS = ("coverage_target", "wall_limit", "max_iterations", "scenario_hash")
"""What a row must share with its task to count as done."""


def check_resume(table: ResultsTable, tasks: dict[str, dict[str, Any]]) -> None:
    """Refuse a resume whose grid runs a key of ``table`` with other parameters than its row."""
    mismatched = []
    for row in table.rows:
        task = tasks.get(row["key"])
        if task is None:
            continue
        for name in RESUME_PARAMETERS:
            wanted = task.get(name) if name != "wall_limit" else float(task.get(name) or 0.0)
            if row[name] != wanted:
                mismatched.append((row["key"], name, row[name], wanted))
                break
    if mismatched:
        key, name, old, new = mismatched[0]
        old_text = "not recorded (an older table)" if old is None else repr(old)
        raise ScenarioError(
            f"{table.path}: {len(mismatched)} of its rows were run with other parameters than this sweep's, "
            f"e.g. {key}: {name} {old_text}, now {new!r}; give another --out, or delete those rows"
        )


def sweep(
    grids: Iterable[Grid] | dict[str, dict[str, Any]],
    out: Path,
    executor: Executor,
    retry_errors: bool = False,
    quiet: bool = False,
) -> SweepReport:
    """Run every key of ``grids`` (or of tasks from :func:`plan_tasks`) that ``out`` does not hold yet.

    One row is appended per finished run. Raises :class:`ScenarioError` before any run
    for a bad grid or a resume with other parameters, and :class:`OutputError` when a
    row cannot be written (the rows before it are kept).
    """
    tasks = grids if isinstance(grids, dict) else plan_tasks(grids)
    table = ResultsTable(out)
    check_resume(table, tasks)
    if retry_errors:
        table.drop_errors()
    done = table.done_keys()
    todo = [task for name, task in tasks.items() if name not in done]
    skipped = len(tasks) - len(todo)
    failed = finished = 0
    log.info("sweep into %s: %d runs in the grid, %d already there, %d to run", out, len(tasks), skipped, len(todo))
    bar = tqdm(total=len(tasks), initial=skipped, unit="run", disable=quiet, file=sys.stderr, dynamic_ncols=True)
    try:
        with interrupt.deferred():  # the executor polls; a row being appended is never cut short
            for row in executor.map_unordered(run_one, todo):
                table.append(row)
                failed += row["status"] == "error"
                finished += 1
                _log_row(row, skipped + finished, len(tasks))
                bar.set_postfix_str(f"{row['key']} {row['status']}, {failed} failed")
                bar.update(1)
    finally:
        bar.close()
    return SweepReport(len(tasks), skipped, len(todo), failed)


def _log_row(row: dict[str, Any], done: int, total: int) -> None:
    if row["status"] != "ok":
        log.info("run %d of %d, %s: error: %s", done, total, row["key"], row["error"])
        return
    log.info("run %d of %d, %s: %s after %d iterations, coverage %.3f, %d violations, %.1f s", done, total,
             row["key"], row["termination"], row["iterations"], row["coverage_final"],
             row["connectivity_violations"], row["wall_s"])  # fmt: skip
