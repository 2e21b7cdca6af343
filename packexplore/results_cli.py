"""``packexplore results diff A B`` and ``packexplore results convert OLD --out NEW``.

::

    packexplore results diff A B [--common] [--ignore COLUMN,...]
    packexplore results convert OLD.csv --out NEW.parquet

``diff`` reads two results tables (CSV or Parquet, any layout :mod:`packexplore.results`
reads) and compares them row by row, by key, on the deterministic columns (not ``wall_s``
and ``nlp_median_ms``, which measure the machine). A column that one of the two tables
cannot hold, because its layout came before it (the metrics of :mod:`sim.metrics` in a
table of the earlier layout), is left out and named, as are the ``--ignore`` columns
(a parameter such as ``wall_limit`` that two sweeps set differently). ``--common``
compares only the keys both tables hold. Exit status 0 when every compared row is equal, 1 otherwise.

``convert`` writes a table in the current layout (the format from ``--out``'s suffix);
it runs nothing and never writes the file it reads.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, TypeVar

from sim.scenario import ScenarioError

ParserT = TypeVar("ParserT", bound=argparse.ArgumentParser)
SHOWN_DIFFERENCES = 20
"""Differing rows printed one per line; the rest are counted."""


def add_commands(subparsers: argparse._SubParsersAction[ParserT]) -> None:
    """Register ``results`` (with ``diff`` and ``convert``) on the ``packexplore`` subparsers."""
    results = subparsers.add_parser("results", help="compare results tables, or convert one to the current layout")
    verbs = results.add_subparsers(dest="verb", required=True, parser_class=type(results))
    diff = verbs.add_parser("diff", help="compare two results tables row by row (not the wall-clock columns)")
    diff.add_argument("first", type=Path, help="a results table (.csv or .parquet, any layout)")
    diff.add_argument("second", type=Path, help="another one")
    diff.add_argument("--common", action="store_true", help="compare only the keys both tables hold")
    diff.add_argument("--ignore", default="", help="more columns to leave out, comma-separated (e.g. wall_limit)")
    diff.set_defaults(handler=diff_command)
    convert = verbs.add_parser("convert", help="write a results table in the current layout")
    convert.add_argument("source", type=Path, help="a results table (.csv or .parquet, any layout)")
    convert.add_argument("--out", type=Path, required=True, help="the table to write, .csv or .parquet")
    convert.set_defaults(handler=convert_command)


def _layout_columns(path: Path) -> set[str]:
    """The current-layout columns the file's own layout holds."""
    from packexplore.results import COLUMNS, METRIC_COLUMNS, ResultsTable

    table = ResultsTable(path)
    return set(COLUMNS) - (set(METRIC_COLUMNS) if not table.current_layout else set())


def compare(first: list[dict[str, Any]], second: list[dict[str, Any]], columns: tuple[str, ...],
            common: bool = False) -> tuple[int, list[str]]:  # fmt: skip
    """How many rows are equal on ``columns``, and one line per row that is not (or is on one side only)."""
    by_key = [{row["key"]: row for row in rows} for rows in (first, second)]
    keys = set(by_key[0]) & set(by_key[1]) if common else set(by_key[0]) | set(by_key[1])
    same, lines = 0, []
    for key in sorted(keys):
        if key not in by_key[0] or key not in by_key[1]:
            lines.append(f"{key}: only in the {'second' if key not in by_key[0] else 'first'} table")
            continue
        a, b = by_key[0][key], by_key[1][key]
        changed = [column for column in columns if a[column] != b[column]]
        if not changed:
            same += 1
            continue
        parts = [f"{c} {_short(a[c])} -> {_short(b[c])}" for c in changed if c != "coverage_trace"]
        parts += ["(coverage_trace differs)"] if "coverage_trace" in changed else []
        lines.append(f"{key}: {', '.join(parts)}")
    return same, lines


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def diff_command(args: argparse.Namespace) -> int:
    """Print the differing rows and a count; 0 if every compared row is equal, else 1."""
    from packexplore.results import COLUMNS, DETERMINISTIC_COLUMNS, read_rows

    ignored = {name.strip() for name in args.ignore.split(",") if name.strip()}
    unknown = sorted(ignored - set(COLUMNS))
    if unknown:
        raise ScenarioError(f"--ignore {args.ignore!r}: no column {unknown[0]!r}; columns: {', '.join(COLUMNS)}")
    first, second = read_rows(args.first), read_rows(args.second)
    held = (_layout_columns(args.first) & _layout_columns(args.second)) - ignored
    columns = tuple(column for column in DETERMINISTIC_COLUMNS if column in held)
    skipped = [column for column in DETERMINISTIC_COLUMNS if column not in held and column not in ignored]
    same, lines = compare(first, second, columns, args.common)
    for line in lines[:SHOWN_DIFFERENCES]:
        print(line)
    if len(lines) > SHOWN_DIFFERENCES:
        print(f"... and {len(lines) - SHOWN_DIFFERENCES} more")
    left_out = f"; not compared (an earlier layout lacks them): {', '.join(skipped)}" if skipped else ""
    left_out += f"; ignored: {', '.join(sorted(ignored))}" if ignored else ""
    print(f"{same} rows equal, {len(lines)} different or on one side only, on {len(columns)} columns "
          f"(wall_s and nlp_median_ms never compared{left_out})")  # fmt: skip
    return 0 if not lines else 1


def convert_command(args: argparse.Namespace) -> int:
    """Write ``--out`` in the current layout from ``source``."""
    from packexplore.results import read_rows, write_rows
    from sim.outputs import check_output

    rows = read_rows(args.source)
    check_output(args.out, "--out", (".csv", ".parquet"), [args.source])
    write_rows(args.out, rows)
    print(f"wrote {args.out}: {len(rows)} rows in the current layout")
    return 0
