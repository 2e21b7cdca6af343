"""``packexplore sweep``: many runs, one row each, resumable, on a pool or on Ray.

Each row is one :class:`~sim.experiments.RunKey` with the run's
:class:`~sim.summary.Summary` flattened (``nlp.median_ms`` -> ``nlp_median_ms``,
``iterations_to_coverage`` -> ``it_0.5`` ... ``it_0.99``, lists as JSON strings), plus
``status`` (``ok`` / ``error``), ``error`` (one line), ``max_iterations``, ``stalls``
(planners that count them: population) and ``coverage_trace`` (JSON list, the
coverage after every iteration, for Fig. 6).

Rows are appended, and flushed, as runs finish; a restart skips every key already in
the table, so a killed sweep resumes where it stopped. A run that raises is a row with
``status = error``; ``--retry-errors`` drops those rows and runs them again.

Everything but ``wall_s`` and ``nlp_median_ms`` is a function of the key alone, so the
same sweep on the pool and on Ray gives the same rows (``DETERMINISTIC_COLUMNS``).
A run cut by the grid's wall limit (termination ``wall limit``) is the exception.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
import time
import traceback
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from sim.executors import Executor
from sim.experiments import Grid, RunKey
from sim.scenario import ScenarioError
from sim.summary import COVERAGE_LEVELS

KEY_COLUMNS = ("key", "planner", "scenario", "robots", "rc", "seed")
SUMMARY_COLUMNS = (
    "iterations", *(f"it_{level}" for level in COVERAGE_LEVELS), "coverage_final", "sim_time",
    "path_length_total", "path_length_per_robot", "connectivity_violations", "min_link_margin", "collisions",
    "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "nlp_median_ms", "wall_s", "termination", "rs",
    "robot_radius",
)  # fmt: skip
COLUMNS = (*KEY_COLUMNS, "status", "error", *SUMMARY_COLUMNS, "max_iterations", "stalls", "coverage_trace")
"""Every row's columns, in file order."""

TIMING_COLUMNS = ("wall_s", "nlp_median_ms")
DETERMINISTIC_COLUMNS = tuple(column for column in COLUMNS if column not in TIMING_COLUMNS)

_INT = {"robots", "seed", "iterations", *(f"it_{level}" for level in COVERAGE_LEVELS), "connectivity_violations",
        "collisions", "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "max_iterations", "stalls"}  # fmt: skip
_FLOAT = {"rc", "coverage_final", "sim_time", "path_length_total", "min_link_margin", "nlp_median_ms", "wall_s",
          "rs", "robot_radius"}  # fmt: skip
WALL_LIMIT = "wall limit"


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


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one key; return its row. Never raises: a failure is a row with ``status = error``."""
    key = RunKey(task["planner"], task["scenario"], task["robots"], task["rc"], task["seed"])
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(asdict(key), key=str(key), max_iterations=task.get("max_iterations"))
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
    from sim.scenario import load_scenario
    from sim.setup import prepare

    run: dict[str, Any] = {"planner": key.planner, "seed": key.seed, "coverage_target": task["coverage_target"]}
    if task.get("max_iterations") is not None:
        run["max_iterations"] = task["max_iterations"]
    scenario = load_scenario(key.scenario).replace(
        source=str(key), pack={"count": key.robots}, comm={"range": key.rc}, map={"seed": key.seed}, run=run
    )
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


class ResultsTable:
    """A sweep's rows in a CSV (stdlib ``csv``) or Parquet (``.parquet``, needs pyarrow) file.

    Args:
        path: the file; created on the first row.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.parquet = self.path.suffix == ".parquet"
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
        """Add one row and get it to disk before returning."""
        row = {column: _from_text(column, _to_text(row.get(column))) for column in COLUMNS}
        self._rows.append(row)
        if self.parquet:
            self._rewrite()
            return
        new = not self.path.exists() or self.path.stat().st_size == 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a", encoding="utf-8", newline="") as file:
            writer = csv.writer(file)
            if new:
                writer.writerow(COLUMNS)
            writer.writerow([_to_text(row[column]) for column in COLUMNS])
            file.flush()

    def _read(self) -> list[dict[str, Any]]:
        if self.parquet:
            return _read_parquet(self.path)
        text = self.path.read_text(encoding="utf-8")
        if text and not text.endswith("\n"):  # a sweep killed mid-write: drop the partial row
            text = text[: text.rfind("\n") + 1]
            self.path.write_text(text, encoding="utf-8")
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is None:
            return []
        if tuple(header) != COLUMNS:
            raise ScenarioError(f"{self.path}: not a sweep table of this version (columns {header[:4]}...)")
        return [{column: _from_text(column, value) for column, value in zip(COLUMNS, values, strict=True)}
                for values in reader if values]  # fmt: skip

    def _rewrite(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        partial = self.path.with_name(self.path.name + ".partial")
        if self.parquet:
            _write_parquet(partial, self._rows)
        else:
            with partial.open("w", encoding="utf-8", newline="") as file:
                writer = csv.writer(file)
                writer.writerow(COLUMNS)
                writer.writerows([_to_text(row[column]) for column in COLUMNS] for row in self._rows)
        os.replace(partial, self.path)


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
        import pyarrow.parquet as pq
    except ImportError:
        raise ScenarioError(f"{path}: reading Parquet needs pyarrow; use a .csv file") from None
    return pq.read_table(path).to_pylist()


def read_results(path: Path) -> list[dict[str, Any]]:
    """The rows of a results file; one-line error if it is missing."""
    if not Path(path).is_file():
        raise ScenarioError(f"{path}: no such results file")
    return ResultsTable(path).rows


# ---- the sweep ----


@dataclass(frozen=True)
class SweepReport:
    """What a sweep did: runs in the grids, already done, run now, failed now."""

    total: int
    skipped: int
    ran: int
    failed: int


def sweep(
    grids: Iterable[Grid], out: Path, executor: Executor, retry_errors: bool = False, quiet: bool = False
) -> SweepReport:
    """Run every key of ``grids`` that ``out`` does not hold yet, appending a row per run."""
    table = ResultsTable(out)
    if retry_errors:
        table.drop_errors()
    done = table.done_keys()
    tasks: dict[str, dict[str, Any]] = {}
    for grid in grids:
        for key in grid.keys():
            tasks.setdefault(str(key), run_task(key, grid))
    todo = [task for name, task in tasks.items() if name not in done]
    skipped = len(tasks) - len(todo)
    failed = 0
    bar = tqdm(total=len(tasks), initial=skipped, unit="run", disable=quiet, file=sys.stderr, dynamic_ncols=True)
    try:
        for row in executor.map_unordered(run_one, todo):
            table.append(row)
            failed += row["status"] == "error"
            bar.set_postfix_str(f"{row['key']} {row['status']}, {failed} failed")
            bar.update(1)
    finally:
        bar.close()
    return SweepReport(len(tasks), skipped, len(todo), failed)
