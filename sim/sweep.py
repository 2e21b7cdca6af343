"""``packexplore sweep``: many runs, one row each, resumable, on a pool or on Ray.

Each row is one :class:`~sim.experiments.RunKey` with the run's
:class:`~sim.summary.Summary` flattened (``nlp.median_ms`` -> ``nlp_median_ms``,
``iterations_to_coverage`` -> ``it_0.5`` ... ``it_0.99``, lists as JSON strings), plus
``status`` (``ok`` / ``error``), ``error`` (one line), ``max_iterations``, ``stalls``
(planners that count them: population) and ``coverage_trace`` (JSON list, the
coverage after every iteration, for Fig. 6).

Rows are appended, and synced, as runs finish; a restart skips every key already in
the table, so a killed sweep resumes where it stopped. A run that raises is a row with
``status = error``; ``--retry-errors`` drops those rows and runs them again.

**Parameters.** Each row also carries what it was run with: ``coverage_target``,
``wall_limit``, ``max_iterations`` and ``scenario_hash`` (the first 16 hex digits of
the SHA-256 of the resolved scenario's TOML, which holds the map, N, R_c, seed and
every limit). A resume whose grid would run a key with other parameters than its
row is refused, naming the key and the parameter; it never reuses the old row.

**Safety.** The whole grid is built and validated (:func:`plan_tasks`) before the
first run. Reading a table never writes it: a partial last line (a sweep killed
mid-write) is ignored, and repaired by the next sweep before it appends, through a
temporary file renamed into place. A CSV row is appended with one write and an
``fsync``, so a full disk loses at most the row being written; Parquet is rewritten
whole through a temporary file. Two sweeps on one table are refused by the lock in
``sim/experiments_cli.py`` (:class:`~sim.outputs.OutputLock`).

Everything but ``wall_s`` and ``nlp_median_ms`` is a function of the key alone, so the
same sweep on the pool and on Ray gives the same rows (``DETERMINISTIC_COLUMNS``).
A run cut by the grid's wall limit (termination ``wall limit``) is the exception.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from sim import interrupt
from sim.executors import Executor
from sim.experiments import Grid, RunKey
from sim.outputs import OutputError, describe, replacing, sync
from sim.scenario import Scenario, ScenarioError
from sim.summary import COVERAGE_LEVELS

KEY_COLUMNS = ("key", "planner", "scenario", "robots", "rc", "seed")
SUMMARY_COLUMNS = (
    "iterations", *(f"it_{level}" for level in COVERAGE_LEVELS), "coverage_final", "sim_time",
    "path_length_total", "path_length_per_robot", "connectivity_violations", "min_link_margin", "collisions",
    "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "nlp_median_ms", "wall_s", "termination", "rs",
    "robot_radius",
)  # fmt: skip
PARAMETER_COLUMNS = ("coverage_target", "wall_limit", "scenario_hash")
OLD_COLUMNS = (*KEY_COLUMNS, "status", "error", *SUMMARY_COLUMNS, "max_iterations", "stalls", "coverage_trace")
"""The layout before rows carried their parameters; still read (the parameters are then empty)."""
COLUMNS = (*OLD_COLUMNS, *PARAMETER_COLUMNS)
"""Every row's columns, in file order."""
STATUSES = ("ok", "error")

TIMING_COLUMNS = ("wall_s", "nlp_median_ms")
DETERMINISTIC_COLUMNS = tuple(column for column in COLUMNS if column not in TIMING_COLUMNS)

_INT = {"robots", "seed", "iterations", *(f"it_{level}" for level in COVERAGE_LEVELS), "connectivity_violations",
        "collisions", "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "max_iterations", "stalls"}  # fmt: skip
_FLOAT = {"rc", "coverage_final", "sim_time", "path_length_total", "min_link_margin", "nlp_median_ms", "wall_s",
          "rs", "robot_radius", "coverage_target", "wall_limit"}  # fmt: skip
WALL_LIMIT = "wall limit"
MAX_RUNS = 1_000_000
"""Most runs one sweep may hold (each key's scenario is built before the first run)."""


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


def task_scenario(task: dict[str, Any], base: Scenario | None = None) -> Scenario:
    """The resolved scenario of one task (``base``: its map's scenario, already loaded)."""
    from sim.scenario import load_scenario

    key = RunKey(task["planner"], task["scenario"], task["robots"], task["rc"], task["seed"])
    run: dict[str, Any] = {"planner": key.planner, "seed": key.seed, "coverage_target": task["coverage_target"]}
    if task.get("max_iterations") is not None:
        run["max_iterations"] = task["max_iterations"]
    base = base if base is not None else load_scenario(key.scenario)
    return base.replace(source=str(key), pack={"count": key.robots}, comm={"range": key.rc}, map={"seed": key.seed},
                        run=run)  # fmt: skip


def scenario_hash(scenario: Scenario) -> str:
    """16 hex digits of the SHA-256 of the resolved scenario's TOML."""
    return hashlib.sha256(scenario.to_toml().encode("utf-8")).hexdigest()[:16]


def plan_tasks(grids: Iterable[Grid]) -> dict[str, dict[str, Any]]:
    """Every run of ``grids`` by key, each scenario built and validated: a bad grid fails here, not row by row."""
    from sim.scenario import load_scenario
    from sim.setup import map_file

    tasks: dict[str, dict[str, Any]] = {}
    bases: dict[str, Scenario] = {}
    grids = list(grids)
    count = sum(math.prod(map(len, (g.planners, g.maps, g.robots, g.rc, g.seeds))) for g in grids)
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
                if world.path is not None and not map_file(world, key.scenario).is_file():
                    raise ScenarioError(f"{key.scenario}: [map] path = {world.path!r}: no such file")
            task["scenario_hash"] = scenario_hash(task_scenario(task, bases[key.scenario]))
            tasks[str(key)] = task
    return tasks


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one key; return its row. Never raises: a failure is a row with ``status = error``."""
    key = RunKey(task["planner"], task["scenario"], task["robots"], task["rc"], task["seed"])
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
    limit = float(task.get("wall_limit") or 0.0)
    began = time.perf_counter()

    def note(progress: Progress) -> None:
        trace.append(round(progress.coverage, 4))
        if limit and time.perf_counter() - began > limit:
            raise _WallLimit

    episode = Episode(prepare(scenario, str(key)), on_progress=note)
    try:
        summary = episode.run()
    except _WallLimit:
        summary = episode.summary
        summary.termination = WALL_LIMIT
    data = summary.to_dict()
    row = {name: data[name] for name in SUMMARY_COLUMNS if name in data}
    row.update({f"it_{level}": value for level, value in data["iterations_to_coverage"].items()})
    row.update({f"nlp_{name}": value for name, value in data["nlp"].items()})
    row["path_length_per_robot"] = json.dumps([round(length, 3) for length in data["path_length_per_robot"]])
    row["coverage_trace"] = json.dumps(trace)
    stalls = getattr(episode.planner, "stalls", None)
    row["stalls"] = int(stalls) if stalls is not None else None
    return row


# ---- the results table ----


def _to_text(value: Any) -> str:
    return "" if value is None else repr(value) if isinstance(value, float) else str(value)


def _from_text(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in _INT:
        return int(text)
    if column in _FLOAT:
        return float(text)
    return text


REQUIRED = {
    "ok": (*KEY_COLUMNS, "iterations", "coverage_final", "connectivity_violations", "wall_s"),
    "error": ("key",),
}
"""Columns a row of each status must fill (the figures read them)."""
JSON_COLUMNS = ("path_length_per_robot", "coverage_trace")


def _json_numbers(text: Any) -> bool:
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        return False
    return isinstance(value, list) and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)


class ResultsTable:
    """A sweep's rows in a CSV (stdlib ``csv``) or Parquet (``.parquet``, needs pyarrow) file.

    Reading never writes the file. A bad table (not UTF-8, a short or long row, a
    field of the wrong type, one key twice) is a one-line :class:`ScenarioError`
    naming the file, the line and the column.

    Args:
        path: the file; created on the first row.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() not in (".csv", ".parquet"):
            raise ScenarioError(f"{self.path}: expected a results table ending in .csv or .parquet")
        self.parquet = self.path.suffix.lower() == ".parquet"
        self._clean = True  # False: a partial last line or the old layout, rewritten before the next append
        self._rows: list[dict[str, Any]] = self._read() if self.path.exists() else []

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Every row, typed (ints, floats, None for empty; JSON columns stay strings)."""
        return list(self._rows)

    def done_keys(self) -> set[str]:
        """Keys that already have a row."""
        return {row["key"] for row in self._rows}

    def drop_errors(self) -> int:
        """Remove the ``error`` rows (to run them again); return how many."""
        kept = [row for row in self._rows if row["status"] != "error"]
        dropped = len(self._rows) - len(kept)
        if dropped:
            self._rows = kept
            self._rewrite()
        return dropped

    def append(self, row: dict[str, Any]) -> None:
        """Add one row and get it to disk before returning.

        Raises:
            OutputError: the row could not be written (disk full); every earlier row is kept.
        """
        row = {column: _from_text(column, _to_text(row.get(column))) for column in COLUMNS}
        self._rows.append(row)
        if self.parquet or not self._clean:
            self._rewrite()
            return
        new = not self.path.exists() or self.path.stat().st_size == 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("a", encoding="utf-8", newline="") as file:
                writer = csv.writer(file)
                if new:
                    writer.writerow(COLUMNS)
                writer.writerow([_to_text(row[column]) for column in COLUMNS])
                file.flush()
                os.fsync(file.fileno())
        except OSError as error:
            self._rows.pop()
            self._clean = False  # part of the row may be on disk; the next sweep repairs it
            raise OutputError(
                f"{self.path}: the row of {row['key']} could not be written ({describe(error)}); "
                f"the {len(self._rows)} rows before it are kept"
            ) from None

    def _read(self) -> list[dict[str, Any]]:
        if not self.path.is_file():
            raise ScenarioError(f"{self.path}: not a regular file; expected a results table")
        if self.parquet:
            return self._checked(_read_parquet(self.path), None)
        try:
            text = self.path.read_bytes().decode("utf-8")
        except UnicodeDecodeError as error:
            raise ScenarioError(f"{self.path}: not a UTF-8 CSV results table (byte {error.start})") from None
        except OSError as error:
            raise ScenarioError(f"{self.path}: cannot be read ({describe(error)})") from None
        if text and not text.endswith("\n"):  # a sweep killed mid-write: ignore the partial row
            text = text[: text.rfind("\n") + 1]
            self._clean = False
        reader = csv.reader(io.StringIO(text))
        try:
            header = next(reader, None)
            if header is None:
                return []
            if tuple(header) not in (COLUMNS, OLD_COLUMNS):
                raise ScenarioError(f"{self.path}: not a sweep table of this version (columns {header[:4]}...)")
            self._clean = self._clean and tuple(header) == COLUMNS
            records = [(reader.line_num, values) for values in reader if values]
        except csv.Error as error:
            raise ScenarioError(f"{self.path}: line {reader.line_num}: not valid CSV ({error})") from None
        rows = []
        for line, values in records:
            if len(values) != len(header):
                raise ScenarioError(f"{self.path}: line {line}: {len(values)} fields, expected {len(header)}")
            row = dict.fromkeys(COLUMNS)
            for column, value in zip(header, values, strict=True):
                try:
                    row[column] = _from_text(column, value)
                except ValueError:
                    kind = "an integer" if column in _INT else "a number"
                    raise ScenarioError(f"{self.path}: line {line}: {column} = {value!r}: expected {kind}") from None
            rows.append(row)
        return self._checked(rows, [line for line, _ in records])

    def _checked(self, rows: list[dict[str, Any]], lines: list[int] | None) -> list[dict[str, Any]]:
        """Refuse rows without a key or status, and a key twice (two sweeps wrote to one table)."""
        seen: dict[str, int] = {}
        for index, row in enumerate(rows):
            where = f"line {lines[index]}" if lines is not None else f"row {index + 1}"
            if not isinstance(row.get("key"), str) or not row["key"]:
                raise ScenarioError(f"{self.path}: {where}: key = {row.get('key')!r}: expected a run key")
            if row.get("status") not in STATUSES:
                raise ScenarioError(f"{self.path}: {where}: status = {row.get('status')!r}: expected ok or error")
            for column in REQUIRED[row["status"]]:
                if row.get(column) is None:
                    raise ScenarioError(f"{self.path}: {where}: {column} is empty; a {row['status']} row needs it")
            for column in JSON_COLUMNS:
                if row.get(column) is not None and not _json_numbers(row[column]):
                    raise ScenarioError(f"{self.path}: {where}: {column} = {row[column][:40]!r}: expected a JSON list of numbers")
            if row["key"] in seen:
                raise ScenarioError(
                    f"{self.path}: {where}: key {row['key']!r} is also in {seen[row['key']]}; "
                    "a key has one row (were two sweeps writing to this table?)"
                )
            seen[row["key"]] = where  # type: ignore[assignment]
        return rows

    def _rewrite(self) -> None:
        with replacing(self.path) as partial:
            if self.parquet:
                _write_parquet(partial, self._rows)
            else:
                with partial.open("w", encoding="utf-8", newline="") as file:
                    writer = csv.writer(file)
                    writer.writerow(COLUMNS)
                    writer.writerows([_to_text(row[column]) for column in COLUMNS] for row in self._rows)
        self._clean = True


def _parquet_schema():  # type: ignore[no-untyped-def]
    import pyarrow as pa

    kind = {**dict.fromkeys(_INT, pa.int64()), **dict.fromkeys(_FLOAT, pa.float64())}
    return pa.schema([(column, kind.get(column, pa.string())) for column in COLUMNS])


def _write_parquet(path: Path, rows: list[dict[str, Any]]) -> None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ScenarioError(f"{path}: writing Parquet needs pyarrow; use a .csv file") from None
    pq.write_table(pa.Table.from_pylist(rows, schema=_parquet_schema()), path)


def _read_parquet(path: Path) -> list[dict[str, Any]]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ScenarioError(f"{path}: reading Parquet needs pyarrow; use a .csv file") from None
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ScenarioError(f"{path}: not a readable Parquet results table ({reason})") from None
    if tuple(table.column_names) not in (COLUMNS, OLD_COLUMNS):
        raise ScenarioError(f"{path}: not a sweep table of this version (columns {table.column_names[:4]}...)")
    schema = _parquet_schema()
    for name in table.column_names:
        if table.schema.field(name).type != schema.field(name).type and table.num_rows:
            raise ScenarioError(f"{path}: column {name}: {table.schema.field(name).type}, expected {schema.field(name).type}")
    return [{**dict.fromkeys(COLUMNS), **row} for row in table.to_pylist()]


def read_results(path: Path) -> list[dict[str, Any]]:
    """The rows of a results file; one-line error if it is missing, unreadable or empty."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"{path}: no such results file")
    rows = ResultsTable(path).rows
    if not rows:
        raise ScenarioError(f"{path}: no rows; expected a results table written by packexplore sweep")
    return rows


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
    failed = 0
    bar = tqdm(total=len(tasks), initial=skipped, unit="run", disable=quiet, file=sys.stderr, dynamic_ncols=True)
    try:
        with interrupt.deferred():  # the executor polls; a row being appended is never cut short
            for row in executor.map_unordered(run_one, todo):
                table.append(row)
                failed += row["status"] == "error"
                bar.set_postfix_str(f"{row['key']} {row['status']}, {failed} failed")
                bar.update(1)
    finally:
        bar.close()
    return SweepReport(len(tasks), skipped, len(todo), failed)
