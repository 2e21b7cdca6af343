"""Every bad input is one clean line: exit status 2, at most two lines on stderr, no
traceback, a message naming the key, flag or file; and no input file is changed.

The cases (``bad_input_cases.py``) call the CLI entry point in-process (``packexplore.cli.main``);
none of them gets as far as running an episode. Each one runs in its own working directory holding
the files below, and the case's ``files`` adds or replaces some.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
import tomllib
import typing
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from packexplore.cli import main
from tests.packexplore.bad_input_cases import BIG, CASES, DEEP, TINY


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
        "{ROW_DEEP_TRACE}": changed("coverage_trace", DEEP).encode(),
        "{ROW_BIG_TRACE}": changed("coverage_trace", f"[{BIG}]").encode(),
        "{ROW_BIG_INT}": changed("robots", BIG).encode(),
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


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_grid_that_is_no_regular_file_is_refused_unread(kind, tmp_path, monkeypatch, capsys):
    """Reading a FIFO waits for a writer forever, and /dev/zero read whole takes every byte of memory."""
    monkeypatch.chdir(tmp_path)
    grid = tmp_path / "g.toml"
    if kind == "fifo":
        os.mkfifo(grid)
    else:
        grid.symlink_to("/dev/zero")
    assert main(["sweep", "g.toml", "--out", "r.csv"]) == 2
    assert "g.toml: not a regular file; expected a grid TOML file" in capsys.readouterr().err



def _scenario_keys() -> list[tuple[str, str]]:
    """Every ``(table, key)`` a scenario takes, from the config dataclasses themselves."""
    from sim.scenario import TABLES, Scenario

    hints = typing.get_type_hints(Scenario)
    return [(table, field.name) for table, attribute in TABLES.items()
            for field in dataclasses.fields(hints[attribute])]  # fmt: skip


def _toml_values() -> st.SearchStrategy[object]:
    """Every kind of value a TOML file holds, nested: integers of any size, floats of any kind, dates."""
    beyond_float = st.integers(min_value=10**309, max_value=10**500) | st.integers(max_value=-(10**309))
    scalars = st.one_of(beyond_float, st.integers(), st.floats(), st.booleans(), st.text(max_size=8),
                        st.datetimes(), st.dates(), st.times())  # fmt: skip
    return st.recursive(scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4),
                        inner, max_size=2), max_leaves=6)  # fmt: skip


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(_scenario_keys()), value=_toml_values())
def test_any_value_at_any_key_is_taken_or_refused_in_one_line(key, value, tmp_path, capsys):
    """``check`` accepts a value (0) or refuses it in one line (2); it never raises, whatever TOML holds."""
    table, name = key
    data = tomllib.loads(TINY)
    data.setdefault(table, {})[name] = value
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    code = main(["check", str(path)])
    err = capsys.readouterr().err
    assert code in (0, 2), err
    assert len(err.strip().splitlines()) == (1 if code == 2 else 0), err


@pytest.mark.parametrize(("config", "needle"), [
    ("a = " + DEEP, "not a readable packexplore recording (nested too deeply)"),
    ('[comm]\nrange = 35.0\nmodel = "path-loss"\nexponent = 0.0001\nthreshold_db = -60.0',
     "its [comm] table cannot be used"),
])  # fmt: skip
def test_a_recording_of_another_writer_is_one_line(config, needle, tmp_path, monkeypatch, capsys):
    """A rerun file that is no packexplore recording: a config nested too deep, a radio that overflows."""
    import rerun as rr

    monkeypatch.chdir(tmp_path)
    stream = rr.RecordingStream("another-writer")
    stream.save("r.rrd")
    stream.log("config", rr.TextDocument(config), static=True)
    stream.set_time("physics_step", sequence=0)
    stream.log("world/robots", rr.Points2D([[1.0, 1.0], [2.0, 2.0]]))
    stream.flush()
    stream.disconnect()
    before = (tmp_path / "r.rrd").read_bytes()
    assert main(["picture", "r.rrd", "--out", "p.png"]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert (tmp_path / "r.rrd").read_bytes() == before and not (tmp_path / "p.png").exists()
