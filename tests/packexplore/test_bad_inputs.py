"""Every bad input is one clean line: exit status 2, at most two lines on stderr, no
traceback, a message naming the key, flag or file; and no input file is changed.

The cases (``bad_input_cases.py``) call the CLI entry point in-process (``packexplore.cli.main``);
none of them gets as far as running an episode. Each one runs in its own working directory holding
the files below, and the case's ``files`` adds or replaces some.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import pytest

from packexplore.cli import main
from tests.packexplore.bad_input_cases import CASES, TINY


@pytest.fixture(scope="module")
def materials(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """Files some cases need that take a run to make: a recording, its damaged copies, results rows."""
    from packexplore.sweep import COLUMNS, ResultsTable

    root = tmp_path_factory.mktemp("materials")
    (root / "s.toml").write_text(TINY, encoding="utf-8")
    recording = root / "good.rrd"
    assert main(["run", str(root / "s.toml"), "--out", str(recording), "--quiet"]) == 0
    good = recording.read_bytes()
    mangled = bytearray(good)
    middle = len(good) // 2
    mangled[middle : middle + 64] = os.urandom(64)
    table = ResultsTable(root / "good.csv")
    row = {"key": "pack|s.toml|N2|rc35|s0", "planner": "pack", "scenario": "s.toml", "robots": 2, "rc": 35.0,
           "seed": 0, "status": "ok", "iterations": 3, "coverage_final": 0.5, "wall_s": 1.0,
           "connectivity_violations": 0,
           "coverage_trace": "[0.1, 0.5]", "coverage_target": 0.9, "wall_limit": 0.0}  # fmt: skip
    table.append(row)
    lines = (root / "good.csv").read_text(encoding="utf-8").splitlines()
    header, good_row = lines[0], lines[1]
    fields = next(csv.reader([good_row]))

    def changed(column: str, value: str) -> str:
        copy = list(fields)
        copy[COLUMNS.index(column)] = value
        text = io.StringIO()
        csv.writer(text).writerow(copy)
        return text.getvalue().strip()

    from packexplore.experiments import Grid
    from packexplore.sweep import plan_tasks

    here = Path.cwd()
    os.chdir(root)  # keys name the scenario as the cases give it, relative to their folder
    try:
        task = plan_tasks([Grid(planners=("pack",), maps=("s.toml",), robots=(2,), seeds=(0,))])
    finally:
        os.chdir(here)
    done = changed("scenario_hash", next(iter(task.values()))["scenario_hash"])
    return {
        "good.rrd": good,
        "cut.rrd": _unreadable_cut(good, root / "cut.rrd"),
        "mangled.rrd": bytes(mangled),
        "good.csv": (root / "good.csv").read_bytes(),
        "{HEADER}": header.encode(),
        "{ROW}": good_row.encode(),
        "{ROW2}": changed("key", "pack|s.toml|N3|rc35|s0").encode(),
        "{ROW_BAD_INT}": changed("robots", "many").encode(),
        "{ROW_BAD_FLOAT}": changed("rc", "wide").encode(),
        "{ROW_BAD_STATUS}": changed("status", "maybe").encode(),
        "{ROW_DONE}": done.encode(),
        "{ROW_BAD_TRACE}": changed("coverage_trace", "up").encode(),
        "{ROW_NO_ITERATIONS}": changed("iterations", "").encode(),
        "{ROW_NO_RC}": changed("rc", "").encode(),
    }


def _unreadable_cut(good: bytes, scratch: Path) -> bytes:
    """``good`` cut inside a frame: a cut that lands on a frame boundary is a shorter
    recording, readable by design, and the compressed frames' sizes vary from run to run."""
    from sim.recording_io import read_recording

    for end in range(len(good) // 3 + 7, len(good) // 2):
        scratch.write_bytes(good[:end])
        try:
            read_recording(scratch)
        except (OSError, ValueError, IndexError, KeyError, TypeError, AttributeError):
            return good[:end]
    raise AssertionError("every cut of the recording reads")


def _content(value: str | bytes, materials: dict[str, bytes]) -> bytes:
    data = value.encode("utf-8") if isinstance(value, str) else value
    for placeholder in sorted((k for k in materials if k.startswith("{")), key=len, reverse=True):
        data = data.replace(placeholder.encode(), materials[placeholder])
    return data


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_bad_input_is_one_clean_line(name, tmp_path, monkeypatch, capsys, materials):
    from sim.outputs import OutputLock

    bad = CASES[name]
    monkeypatch.chdir(tmp_path)
    for file, content in {"good.rrd": materials["good.rrd"], "good.csv": materials["good.csv"],
                          "cut.rrd": materials["cut.rrd"], "mangled.rrd": materials["mangled.rrd"],
                          **bad.files}.items():  # fmt: skip
        if file.endswith(".keep"):
            (tmp_path / file.removesuffix(".keep")).mkdir()
        else:
            (tmp_path / file).write_bytes(_content(content, materials))
    before = {path: path.read_bytes() for path in tmp_path.rglob("*") if path.is_file()}
    with OutputLock(tmp_path / "locked.rrd", "test"), OutputLock(tmp_path / "locked.csv", "test"):
        try:
            code = main(list(bad.argv))
        except SystemExit as exit:  # argparse's --help/--version only
            code = exit.code
    _, stderr = capsys.readouterr()
    lines = stderr.strip().splitlines()
    assert code == bad.code, stderr
    assert 1 <= len(lines) <= 2, stderr
    assert "Traceback" not in stderr
    assert bad.needle in stderr, stderr
    for path, content in before.items():  # no command writes a file it reads
        assert path.read_bytes() == content, f"{path.name} was changed"


def test_there_are_enough_cases():
    assert len(CASES) >= 120
