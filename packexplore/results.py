"""A sweep's results table: CSV or Parquet, one row per run, read without ever being written.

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
from sim.scenario import ScenarioError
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
PREVIOUS_COLUMNS = (*OLD_COLUMNS, *PARAMETER_COLUMNS)
"""The layout before rows named their comm model (issue 15); still read (``comm_model`` then empty: the disc)."""
COLUMNS = (*PREVIOUS_COLUMNS, "comm_model")
"""Every row's columns, in file order."""
LAYOUTS = (COLUMNS, PREVIOUS_COLUMNS, OLD_COLUMNS)
"""The layouts a table may have; it is rewritten in ``COLUMNS`` before the next append."""
STATUSES = ("ok", "error")

TIMING_COLUMNS = ("wall_s", "nlp_median_ms")
DETERMINISTIC_COLUMNS = tuple(column for column in COLUMNS if column not in TIMING_COLUMNS)

_INT = {"robots", "seed", "iterations", *(f"it_{level}" for level in COVERAGE_LEVELS), "connectivity_violations",
        "collisions", "halts", "nlp_solves", "nlp_failures", "nlp_fallbacks", "max_iterations", "stalls"}  # fmt: skip
_FLOAT = {"rc", "coverage_final", "sim_time", "path_length_total", "min_link_margin", "nlp_median_ms", "wall_s",
          "rs", "robot_radius", "coverage_target", "wall_limit"}  # fmt: skip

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
            if tuple(header) not in LAYOUTS:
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
            for column in JSON_COLUMNS:
                if row.get(column) is not None and not _json_numbers(row[column]):
                    raise ScenarioError(
                        f"{self.path}: {where}: {column} = {row[column][:40]!r}: expected a JSON list of numbers")
            if row["key"] in seen:
                raise ScenarioError(
                    f"{self.path}: {where}: key {row['key']!r} is also in {seen[row['key']]}; "
                    "a key has one row (were two sweeps writing to this table?)"
                )
            seen[row["key"]] = where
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


def _parquet_schema() -> Any:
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
    if tuple(table.column_names) not in LAYOUTS:
        raise ScenarioError(f"{path}: not a sweep table of this version (columns {table.column_names[:4]}...)")
    schema = _parquet_schema()
    for name in table.column_names:
        if table.schema.field(name).type != schema.field(name).type and table.num_rows:
            raise ScenarioError(
                f"{path}: column {name}: {table.schema.field(name).type}, expected {schema.field(name).type}")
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
