"""Logging: ``-v`` / ``--log-level`` on the CLI, and a library that is silent until configured."""

from __future__ import annotations

import logging
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from packexplore import cli
from sim.maps import FREE, OCCUPIED, write_map_saver

TINY = 'name = "tiny"\n[map]\nwidth = 96\nheight = 96\nobstacles = 2\nstart = [20, 20]\n[pack]\ncount = 3\n' \
       "[run]\nmax_iterations = 3\n"  # fmt: skip
LEVEL_NAMES = ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "packexplore.cli", *args], capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def _main(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """``packexplore ARGS`` in this process: the status, stdout and stderr."""
    capsys.readouterr()
    status = cli.main(list(args))
    out, err = capsys.readouterr()
    return status, out, err


def _levels(stderr: str) -> set[str]:
    """The levels of the log lines in ``stderr`` (``LEVEL packexplore...: message``)."""
    return {line.split()[0] for line in stderr.splitlines() if line.split()[:1] and line.split()[0] in LEVEL_NAMES
            and line.split()[1].startswith("packexplore")}  # fmt: skip


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    return path


def test_verbose_shows_info_lines_of_every_iteration_and_no_debug(tiny, capsys):
    status, _, err = _main(capsys, "run", str(tiny), "--no-record", "--quiet", "-v")
    assert status == 0, err
    assert _levels(err) == {"INFO"}
    for iteration in range(3):
        assert f"INFO packexplore.sim.loop: iteration {iteration}: coverage " in err
    assert "INFO packexplore.sim.loop: end: max iterations at iteration 3" in err
    assert "INFO packexplore.sim.setup: world of " in err


@pytest.mark.parametrize("flags", [("--log-level", "debug"), ("--log-level", "DEBUG"), ("-vv",)])
def test_log_level_debug_and_vv_show_debug_lines(tiny, flags, capsys):
    status, _, err = _main(capsys, "run", str(tiny), "--no-record", "--quiet", *flags)
    assert status == 0, err
    assert _levels(err) == {"DEBUG", "INFO"}
    assert "DEBUG packexplore.sim.loop: trajectory: " in err
    assert "DEBUG packexplore.sim.scenario: scenario tiny read from " in err


@pytest.mark.parametrize(("flags", "levels"), [(("-v", "check"), {"INFO"}), (("--log-level", "debug", "check"),
                         {"DEBUG", "INFO"}), (("--log-level", "info", "check", "-vv"), {"DEBUG", "INFO"}),
                         (("-vv", "check", "--log-level", "error"), {"DEBUG", "INFO"}),
                         (("check", "--log-level", "error"), set())])  # fmt: skip
def test_the_options_work_before_and_after_the_command_and_the_more_verbose_wins(tiny, capsys, flags, levels):
    status, _, err = _main(capsys, *flags, str(tiny))
    assert status == 0, err
    assert _levels(err) == levels


@pytest.mark.parametrize("command", [("check", "paper-sparse"), ("run", "--no-record"), ("sweep", "--maps", "x")])
def test_a_bad_level_is_one_line_naming_the_option_the_value_and_the_levels(command):
    result = _cli(*command, "--log-level", "loud")
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr, result.stderr
    assert "argument --log-level: --log-level 'loud': expected one of debug, info, warning, error, critical" \
        in result.stderr


def test_the_default_output_has_no_log_lines(tiny):
    quiet = _cli("run", str(tiny), "--no-record", "--quiet")
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""
    default = _cli("run", str(tiny), "--no-record")
    assert default.returncode == 0
    assert _levels(default.stderr) == set()
    assert "coverage [" in default.stderr  # the progress bar, as before
    assert default.stdout.splitlines()[0].strip().startswith("scenario  tiny")  # the summary, as before


def test_the_log_lines_go_to_stderr_only(tiny, capsys):
    assert cli.main(["check", str(tiny)]) == 0
    plain = capsys.readouterr()
    assert cli.main(["check", str(tiny), "-vv"]) == 0
    verbose = capsys.readouterr()
    assert verbose.out == plain.out and plain.err == ""
    assert _levels(verbose.err) == {"DEBUG", "INFO"}


def test_main_leaves_the_logging_configuration_as_it_found_it(tiny, capsys):
    logger = logging.getLogger("packexplore")
    before = (list(logger.handlers), logger.level)
    assert cli.main(["check", str(tiny), "-vv"]) == 0
    assert cli.main(["check", str(tiny), "--log-level", "nope"]) == 2
    assert (list(logger.handlers), logger.level) == before
    capsys.readouterr()


def test_a_map_file_logs_its_loading_and_tracing(tmp_path, capsys):
    cells = np.full((40, 60), FREE, dtype=np.uint8)
    cells[15:25, 25:35] = OCCUPIED
    write_map_saver(cells, tmp_path / "room.yaml", resolution=1.0)
    scenario = tmp_path / "room.toml"
    scenario.write_text('name = "room"\n[map]\npath = "room.yaml"\n[pack]\ncount = 2\n', encoding="utf-8")
    status, _, err = _main(capsys, "check", str(scenario), "-vv")
    assert status == 0, err
    assert "INFO packexplore.sim.maps: map " in err and "60x40 pixels" in err
    assert "DEBUG packexplore.sim.maps.raster: traced " in err


def test_a_sweep_logs_one_line_per_run_and_not_the_runs_own_lines(tiny, tmp_path):
    out = tmp_path / "r.csv"
    result = _cli("sweep", "--maps", str(tiny), "--planners", "pack", "--robots", "2,3", "--seeds", "0",
                  "--workers", "1", "--quiet", "--out", str(out), "-v")  # fmt: skip
    assert result.returncode == 0, result.stderr
    runs = [line for line in result.stderr.splitlines() if line.startswith("INFO packexplore.sweep: run ")]
    assert sorted(line.split(",")[0] for line in runs) == [f"INFO packexplore.sweep: run {n} of 2" for n in (1, 2)]
    assert "INFO packexplore.sweep: sweep into " in result.stderr
    assert "packexplore.sim.loop" not in result.stderr  # the workers keep their per-iteration lines


# ---- the library, without the CLI ----

SILENT_RUN = """
import sys
from core.log import get_logger
from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare

Episode(prepare(load_scenario(sys.argv[1]))).run()
get_logger("sim.loop").warning("a warning nobody asked to see")
import logging
assert logging.getLogger().handlers == [], logging.getLogger().handlers
assert [type(h) for h in logging.getLogger("packexplore").handlers] == [logging.NullHandler]
"""


def test_the_library_prints_nothing_and_adds_no_handler_without_configuration(tiny):
    result = subprocess.run([sys.executable, "-c", SILENT_RUN, str(tiny)], capture_output=True, text=True,
                            timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""


def test_the_library_logs_each_iteration_to_a_configured_logger(tiny, caplog):
    from sim.loop import Episode
    from sim.scenario import load_scenario
    from sim.setup import prepare

    with caplog.at_level(logging.DEBUG, logger="packexplore"):
        Episode(prepare(load_scenario(tiny))).run()
    loop = [record for record in caplog.records if record.name == "packexplore.sim.loop"]
    assert [r.getMessage().split(":")[0] for r in loop if r.levelno == logging.INFO and "coverage" in r.getMessage()
            and r.getMessage().startswith("iteration")] == ["iteration 0", "iteration 1", "iteration 2"]  # fmt: skip
    assert any(r.levelno == logging.DEBUG and r.getMessage().startswith("trajectory: ") for r in loop)
    assert all(record.levelno < logging.WARNING for record in caplog.records)  # a correct run warns of nothing


def test_no_library_module_configures_logging_or_prints():
    root = Path(__file__).resolve().parents[2]
    configuring = re.compile(r"\b(basicConfig|addHandler|setLevel|dictConfig|fileConfig|print)\(|sys\.std(err|out)")
    found = [f"{path.relative_to(root)}: {match.group(0)}" for package in ("core", "sim", "planner", "trajopt")
             for path in sorted((root / package).rglob("*.py"))
             for match in configuring.finditer(path.read_text(encoding="utf-8"))]  # fmt: skip
    assert found == ["core/log.py: addHandler("]  # the NullHandler, the standard library's recipe for libraries
