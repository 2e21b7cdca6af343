"""The results layer: plain column names, native lists, a pyarrow Table, earlier layouts, diff and convert."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from packexplore.cli import main
from packexplore.results import COLUMNS, LEGACY_LAYOUTS, LIST_COLUMNS, ResultsTable, read_results, read_rows

ROW = {"key": "pack|s|N2|rc35|s0", "planner": "pack", "scenario": "s", "robots": 2, "rc": 35.0, "seed": 0,
       "status": "ok", "iterations": 7, "it50": 3, "it90": 7, "coverage_final": 0.91, "connectivity_violations": 0,
       "wall_s": 1.5, "path_length_per_robot": [1.25, 2.5], "coverage_trace": [0.1, 0.5, 0.91],
       "coverage_per_robot": [0.6, 0.7], "overlap_ratio": 0.43, "t90_s": 12.5}  # fmt: skip


def test_column_names_are_identifiers_and_parquet_lists_are_native(tmp_path: Path):
    assert all(name.isidentifier() for name in COLUMNS)
    table = ResultsTable(tmp_path / "r.parquet")
    table.append(ROW)
    stored = pq.read_table(tmp_path / "r.parquet")
    for column in LIST_COLUMNS:
        assert stored.schema.field(column).type == pa.list_(pa.float64())
    assert stored.column("coverage_trace").to_pylist() == [[0.1, 0.5, 0.91]]
    assert stored.column("it90").to_pylist() == [7]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_read_results_is_a_pyarrow_table_of_the_current_layout(tmp_path: Path, suffix: str):
    path = tmp_path / f"r{suffix}"
    ResultsTable(path).append(ROW)
    table = read_results(path)
    assert isinstance(table, pa.Table)
    assert tuple(table.column_names) == COLUMNS
    assert table.column("path_length_per_robot").to_pylist() == [[1.25, 2.5]]
    assert table.column("overlap_ratio").to_pylist() == [0.43]
    assert table.column("it80").to_pylist() == [None]


def _legacy_csv(path: Path, trace: str = "[0.1, 0.5, 0.91]") -> None:
    """A row as the sweep wrote it before: dotted names, lists as JSON text, no metrics."""
    header = LEGACY_LAYOUTS[1]
    values = {"key": "pack|s|N2|rc35|s0", "planner": "pack", "scenario": "s", "robots": "2", "rc": "35.0",
              "seed": "0", "status": "ok", "iterations": "7", "it_0.5": "3", "it_0.9": "7", "coverage_final": "0.91",
              "connectivity_violations": "0", "wall_s": "1.5", "path_length_per_robot": "[1.25, 2.5]",
              "coverage_trace": trace}  # fmt: skip
    with path.open("w", encoding="utf-8", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(header)
        writer.writerow([values.get(column, "") for column in header])


def test_an_earlier_layout_is_read_with_its_names_mapped_and_lists_parsed(tmp_path: Path):
    path = tmp_path / "old.csv"
    _legacy_csv(path)
    before = path.read_bytes()
    (row,) = read_rows(path)
    assert row["it90"] == 7 and row["it50"] == 3 and row["it80"] is None
    assert row["coverage_trace"] == [0.1, 0.5, 0.91] and row["path_length_per_robot"] == [1.25, 2.5]
    assert row["overlap_ratio"] is None and row["coverage_per_robot"] is None  # not measured then
    assert path.read_bytes() == before  # reading never writes
    assert not ResultsTable(path).current_layout


def test_convert_writes_the_current_layout_and_diff_finds_it_equal(tmp_path: Path, capsys):
    old = tmp_path / "old.csv"
    _legacy_csv(old)
    new = tmp_path / "new.parquet"
    assert main(["results", "convert", str(old), "--out", str(new)]) == 0
    assert tuple(pq.read_table(new).column_names) == COLUMNS
    assert main(["results", "diff", str(old), str(new)]) == 0
    out = capsys.readouterr().out
    assert "1 rows equal, 0 different" in out and "not compared (an earlier layout lacks them): t90_s" in out
    changed = tmp_path / "changed.csv"
    _legacy_csv(changed, trace="[0.1, 0.5, 0.92]")
    assert main(["results", "diff", str(new), str(changed)]) == 1
    assert "pack|s|N2|rc35|s0: (coverage_trace differs)" in capsys.readouterr().out


def test_diff_names_keys_on_one_side_and_common_leaves_them_out(tmp_path: Path, capsys):
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    ResultsTable(first).append(ROW)
    table = ResultsTable(second)
    table.append(ROW)
    table.append({**ROW, "key": "pack|s|N3|rc35|s0", "robots": 3})
    assert main(["results", "diff", str(first), str(second)]) == 1
    assert "pack|s|N3|rc35|s0: only in the second table" in capsys.readouterr().out
    assert main(["results", "diff", str(first), str(second), "--common"]) == 0


def test_a_list_column_that_is_not_a_list_of_numbers_is_one_line(tmp_path: Path, capsys):
    path = tmp_path / "old.csv"
    _legacy_csv(path, trace=json.dumps(["a"]))
    assert main(["results", "diff", str(path), str(path)]) == 2
    assert "line 2: coverage_trace = '[\"a\"]': expected a JSON list of numbers" in capsys.readouterr().err


def test_diff_can_ignore_a_parameter_two_sweeps_set_differently(tmp_path: Path, capsys):
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    ResultsTable(first).append({**ROW, "wall_limit": 120.0})
    ResultsTable(second).append({**ROW, "wall_limit": 0.0})
    assert main(["results", "diff", str(first), str(second)]) == 1
    assert "wall_limit 120.0 -> 0.0" in capsys.readouterr().out
    assert main(["results", "diff", str(first), str(second), "--ignore", "wall_limit"]) == 0
    assert "ignored: wall_limit" in capsys.readouterr().out
    assert main(["results", "diff", str(first), str(second), "--ignore", "wall_limt"]) == 2
    assert "--ignore 'wall_limt': no column 'wall_limt'" in capsys.readouterr().err
