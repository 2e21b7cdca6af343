"""A sweep's results table: Parquet or CSV, one row per run, read without ever being written.

**Layout.** Column names are plain identifiers (``it90``: the first iteration at 90 %
coverage). In Parquet the lists (``path_length_per_robot``, ``coverage_per_robot``,
``coverage_trace``, ``time_trace``) are native ``list<double>`` columns; a CSV, having no lists, holds
them as JSON text. :func:`read_results` returns a :class:`pyarrow.Table` (pyarrow is
already a dependency, through rerun-sdk and the Parquet files; ``table.to_pandas()`` or
``polars.from_arrow(table)`` hand it to either library, and neither is needed here).
Tables of the earlier layouts (``it_0.9``, lists as JSON strings, without the metrics of
:mod:`sim.metrics`) are still read: their names are mapped, their lists parsed, the
missing metrics are null, and a sweep that appends to one rewrites it in the current
layout first. ``packexplore results convert OLD --out NEW`` writes one in the current
layout without running anything; ``packexplore results diff A B`` compares rows.

Reading never writes the file. A bad table (not UTF-8, a short or long row, a field
of the wrong type, an empty column a row needs, one key twice) is a one-line
:class:`~sim.scenario.ScenarioError` naming the file, the line and the column. A
partial last line (a sweep killed mid-write) is ignored, and repaired by the next
sweep before it appends, through a temporary file renamed into place. A CSV row is
appended with one write and an ``fsync``, so a full disk loses at most the row being
written (:class:`~sim.outputs.OutputError`); Parquet is rewritten whole through a
temporary file. Two sweeps on one table are refused by the lock the ``sweep``
command takes (:class:`~sim.outputs.OutputLock`). Columns: :mod:`packexplore.sweep`.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

from sim.outputs import OutputError, describe, replacing
from sim.scenario import MAX_INT, PARSE_FAILURES, ScenarioError
from sim.summary import COVERAGE_LEVELS

KEY_COLUMNS = ("key", "planner", "scenario", "robots", "rc", "seed")
LEVEL_COLUMNS = {level: f"it{round(float(level) * 100)}" for level in COVERAGE_LEVELS}
"""Coverage level -> the column of the first iteration at it: ``"0.9"`` -> ``it90``."""
SUMMARY_COLUMNS = (
    "iterations", *LEVEL_COLUMNS.values(), "coverage_final", "sim_time",
    "path_length_total", "path_length_per_robot", "connectivity_violations", "min_link_margin", "collisions",
    "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "nlp_median_ms", "wall_s", "termination", "rs",
    "robot_radius",
)  # fmt: skip
PARAMETER_COLUMNS = ("coverage_target", "wall_limit", "scenario_hash")
METRIC_COLUMNS = ("t90_s", "t_total_s", "path_length_90", "overlap_ratio", "coverage_std", "coverage_per_robot")
"""The field's metrics (:mod:`sim.metrics`); null in rows read from an earlier layout."""
COLUMNS = (*KEY_COLUMNS, "status", "error", *SUMMARY_COLUMNS, "max_iterations", "stalls", "coverage_trace",
           *PARAMETER_COLUMNS, *METRIC_COLUMNS, "comm_model", "time_trace")  # fmt: skip
"""Every row's columns, in file order."""
COMM_LAYOUT = COLUMNS[:-1]
"""The layout before rows carried ``time_trace`` (issue #16): still read, ``time_trace`` then empty."""
METRICS_LAYOUT = COLUMNS[:-2]
"""The layout before rows named their comm model (issue 15): still read, ``comm_model`` then
empty (the disc)."""
CURRENT_LAYOUTS = (COLUMNS, COMM_LAYOUT, METRICS_LAYOUT)
"""The layouts with native lists and the metrics, the current one first."""
LIST_COLUMNS = ("path_length_per_robot", "coverage_trace", "coverage_per_robot", "time_trace")
STATUSES = ("ok", "error")

LEGACY_NAMES = {f"it_{level}": column for level, column in LEVEL_COLUMNS.items()}
"""Earlier layouts' names of the renamed columns."""
_RENAMED_BACK = {column: old for old, column in LEGACY_NAMES.items()}
_LEGACY_FIRST = tuple(_RENAMED_BACK.get(column, column) for column in COLUMNS[: COLUMNS.index("coverage_target")])
LEGACY_LAYOUTS = (_LEGACY_FIRST, (*_LEGACY_FIRST, *PARAMETER_COLUMNS))
"""The layouts before this one, still read: without the parameters, then with them (both
with dotted names, lists as JSON strings and no metrics)."""

TIMING_COLUMNS = ("wall_s", "nlp_median_ms")
DETERMINISTIC_COLUMNS = tuple(column for column in COLUMNS if column not in TIMING_COLUMNS)

_INT = {"robots", "seed", "iterations", *LEVEL_COLUMNS.values(), "connectivity_violations",
        "collisions", "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "max_iterations", "stalls"}  # fmt: skip
_FLOAT = {"rc", "coverage_final", "sim_time", "path_length_total", "min_link_margin", "nlp_median_ms", "wall_s",
          "rs", "robot_radius", "coverage_target", "wall_limit", "t90_s", "t_total_s", "path_length_90",
          "overlap_ratio", "coverage_std"}  # fmt: skip


class _BadList(ValueError):
    """A list column's text is not a JSON list of numbers."""


def _to_text(value: Any) -> str:
    if isinstance(value, list | tuple):
        return json.dumps(list(value))
    return "" if value is None else repr(value) if isinstance(value, float) else str(value)


def _from_text(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in _INT:
        value = int(text)
        if abs(value) > MAX_INT:  # the Parquet layout and the figures hold int64
            raise ValueError(text)
        return value
    if column in _FLOAT:
        return float(text)
    if column in LIST_COLUMNS:
        return _number_list(text)
    return text


def _number_list(text: str) -> list[float]:
    """A JSON list of numbers as floats; :class:`_BadList` otherwise."""
    try:
        value = json.loads(text)
        if not isinstance(value, list) or not all(type(v) in (int, float) for v in value):  # no bools
            raise _BadList(text)
        numbers = [float(v) for v in value]  # OverflowError: an integer beyond float's range
    except (TypeError, OverflowError, *PARSE_FAILURES):
        raise _BadList(text) from None
    return numbers


REQUIRED = {
    "ok": (*KEY_COLUMNS, "iterations", "coverage_final", "connectivity_violations", "wall_s"),
    "error": ("key",),
}
"""Columns a row of each status must fill (the figures read them)."""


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
        self._clean = True  # False: a partial last line or an earlier layout, rewritten before the next append
        self.current_layout = True
        """False for a table of an earlier layout (it lacks the metric columns)."""
        self._rows: list[dict[str, Any]] = self._read() if self.path.exists() else []

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Every row, typed (ints, floats, lists of floats, None for empty)."""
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
            rows, current = _read_parquet(self.path)
            self._clean = self.current_layout = current
            return self._checked(rows, None)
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
            if tuple(header) not in (*CURRENT_LAYOUTS, *LEGACY_LAYOUTS):
                raise ScenarioError(f"{self.path}: not a sweep table of this version (columns {header[:4]}...)")
            self.current_layout = tuple(header) == COLUMNS
            self._clean = self._clean and self.current_layout
            header = [LEGACY_NAMES.get(name, name) for name in header]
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
                except _BadList:
                    raise ScenarioError(f"{self.path}: line {line}: {column} = {value[:40]!r}: "
                                        "expected a JSON list of numbers") from None  # fmt: skip
                except ValueError:
                    kind = "an integer" if column in _INT else "a number"
                    raise ScenarioError(f"{self.path}: line {line}: {column} = {value[:40]!r}: expected {kind}"
                                        f"{' from -2^63 to 2^63-1' if column in _INT else ''}") from None  # fmt: skip
            rows.append(row)
        return self._checked(rows, [line for line, _ in records])

    def _checked(self, rows: list[dict[str, Any]], lines: list[int] | None) -> list[dict[str, Any]]:
        """Refuse rows without a key or status, and a key twice (two sweeps wrote to one table)."""
        seen: dict[str, str] = {}
        for index, row in enumerate(rows):
            where = f"line {lines[index]}" if lines is not None else f"row {index + 1}"
            if not isinstance(row.get("key"), str) or not row["key"]:
                raise ScenarioError(f"{self.path}: {where}: key = {row.get('key')!r}: expected a run key")
            if row.get("status") not in STATUSES:
                raise ScenarioError(f"{self.path}: {where}: status = {row.get('status')!r}: expected ok or error")
            for column in REQUIRED[row["status"]]:
                if row.get(column) is None:
                    raise ScenarioError(f"{self.path}: {where}: {column} is empty; a {row['status']} row needs it")
            if row["key"] in seen:
                raise ScenarioError(
                    f"{self.path}: {where}: key {row['key']!r} is also in {seen[row['key']]}; "
                    "a key has one row (were two sweeps writing to this table?)"
                )
            seen[row["key"]] = where
        return rows

    def _rewrite(self) -> None:
        write_rows(self.path, self._rows)
        self._clean = True
        self.current_layout = True


def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write ``rows`` whole, in the current layout, to ``path`` (its suffix picks CSV or Parquet),
    through a temporary file renamed into place."""
    rows = [{column: _from_text(column, _to_text(row.get(column))) for column in COLUMNS} for row in rows]
    with replacing(path) as partial:
        if path.suffix.lower() == ".parquet":
            _write_parquet(partial, rows)
        else:
            with partial.open("w", encoding="utf-8", newline="") as file:
                writer = csv.writer(file)
                writer.writerow(COLUMNS)
                writer.writerows([_to_text(row[column]) for column in COLUMNS] for row in rows)


def _parquet_schema(columns: tuple[str, ...] = COLUMNS, lists_as_text: bool = False) -> Any:
    import pyarrow as pa

    kind = {**dict.fromkeys(_INT, pa.int64()), **dict.fromkeys(_FLOAT, pa.float64()),
            **dict.fromkeys(LIST_COLUMNS, pa.string() if lists_as_text else pa.list_(pa.float64()))}  # fmt: skip
    return pa.schema([(column, kind.get(LEGACY_NAMES.get(column, column), pa.string())) for column in columns])


def _write_parquet(path: Path, rows: list[dict[str, Any]]) -> None:
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise ScenarioError(f"{path}: writing Parquet needs pyarrow; use a .csv file") from None
    pq.write_table(as_table(rows), path)


def _read_parquet(path: Path) -> tuple[list[dict[str, Any]], bool]:
    """The rows, and whether the file has the current layout."""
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
    names = tuple(table.column_names)
    if names not in (*CURRENT_LAYOUTS, *LEGACY_LAYOUTS):
        raise ScenarioError(f"{path}: not a sweep table of this version (columns {table.column_names[:4]}...)")
    current = names == COLUMNS
    schema = _parquet_schema(names, lists_as_text=names in LEGACY_LAYOUTS)
    for name in names:
        if table.schema.field(name).type != schema.field(name).type and table.num_rows:
            raise ScenarioError(
                f"{path}: column {name}: {table.schema.field(name).type}, expected {schema.field(name).type}")
    rows = []
    for index, record in enumerate(table.to_pylist()):
        row = dict.fromkeys(COLUMNS)
        for name, value in record.items():
            column = LEGACY_NAMES.get(name, name)
            if column in LIST_COLUMNS and isinstance(value, str):
                try:
                    value = _number_list(value)
                except _BadList:
                    raise ScenarioError(f"{path}: row {index + 1}: {column} = {value[:40]!r}: "
                                        "expected a JSON list of numbers") from None  # fmt: skip
            row[column] = value
        rows.append(row)
    return rows, current


def as_table(rows: list[dict[str, Any]]) -> Any:
    """``rows`` as a :class:`pyarrow.Table` of the current layout (lists as ``list<double>``)."""
    import pyarrow as pa

    return pa.Table.from_pylist(rows, schema=_parquet_schema())


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a results file as dicts; one-line error if it is missing, unreadable or empty."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"{path}: no such results file")
    rows = ResultsTable(path).rows
    if not rows:
        raise ScenarioError(f"{path}: no rows; expected a results table written by packexplore sweep")
    return rows


def read_results(path: Path) -> Any:
    """A results file (either format, any layout) as a :class:`pyarrow.Table` of the current layout.

    One-line :class:`ScenarioError` if it is missing, unreadable or empty.
    """
    return as_table(read_rows(path))
