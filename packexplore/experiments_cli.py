"""The ``sweep`` and ``figures`` subcommands; ``packexplore/cli.py`` calls :func:`add_commands`.

::

    packexplore sweep [GRID.toml] --out results.csv [--planners pack,population] [--maps paper-sparse]
                      [--robots 2,5,7] [--rc 30,35,40] [--seeds 0-4] [--max-iterations N]
                      [--coverage-target F] [--wall-limit S] [--executor local|ray|serial]
                      [--address ADDR] [--workers K] [--retry-errors] [--quiet]
    packexplore sweep --preset paper-quick [--out results/paper-quick/results.csv] [--format png|pdf|svg]
    packexplore figures RESULTS --out DIR [--format png|pdf|svg]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from packexplore.executors import EXECUTORS, make_executor
from packexplore.experiments import (
    PRESETS,
    Grid,
    load_grid,
    parse_list,
    preset_grids,
    with_overrides,
)
from sim import interrupt
from sim.config import MAX_ITERATIONS
from sim.scenario import ScenarioError

ParserT = TypeVar("ParserT", bound=argparse.ArgumentParser)
FORMATS = ("png", "pdf", "svg")
"""``packexplore.chart.FORMATS``, named here so that building the parser does not import matplotlib."""
NumberT = TypeVar("NumberT", int, float)


def add_commands(subparsers: argparse._SubParsersAction[ParserT]) -> None:
    """Register ``sweep`` and ``figures`` on the ``packexplore`` subparsers (``parser_class`` is kept)."""
    run = subparsers.add_parser("sweep", help="run planners x maps x N x R_c x seeds, one row per run")
    run.add_argument("grid", nargs="?", type=Path, help="grid TOML (see packexplore/experiments.py)")
    run.add_argument("--preset", choices=sorted(PRESETS), help="a named sweep; draws the figures when done")
    run.add_argument("--out", type=Path, help="results table, .csv or .parquet (default results/<preset>/results.csv)")
    run.add_argument("--planners", help="comma-separated planner names")
    run.add_argument("--maps", help="comma-separated scenario names or files")
    run.add_argument("--robots", help="N values, e.g. 2,5,7 or 2-14")
    run.add_argument("--rc", help="R_c values, e.g. 30,35,40")
    run.add_argument("--seeds", help="seeds, e.g. 0-4")
    run.add_argument("--comm-models", help="[comm] model values, e.g. disc,line-of-sight (default: each scenario's)")
    run.add_argument("--base-speeds", help="[base] speed values for scenarios with a base, e.g. 0,2,5,8")
    run.add_argument("--max-iterations", type=_number(int, "--max-iterations"), help="iteration limit of every planner")
    run.add_argument("--coverage-target", type=_number(float, "--coverage-target"),
                     help="stop each run at this coverage")
    run.add_argument("--wall-limit", type=_number(float, "--wall-limit"),
                     help="cut each run after this many seconds (0: none)")
    run.add_argument("--executor", choices=EXECUTORS, default="local", help="local process pool (default), ray, serial")
    run.add_argument("--address", help="Ray cluster address (default: a local instance)")
    run.add_argument("--workers", type=_number(int, "--workers"),
                     help="processes (local) or CPUs of a local Ray instance; default all cores")
    run.add_argument("--retry-errors", action="store_true", help="run again the rows that failed")
    run.add_argument("--figures", type=Path, help="with --preset: where to draw (default: beside the results)")
    run.add_argument("--format", choices=FORMATS, help="with --preset: figure format (default png)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=sweep_command)

    draw = subparsers.add_parser("figures", help="draw the paper's figures and a table from sweep results")
    draw.add_argument("results", type=Path, help="results table written by packexplore sweep")
    draw.add_argument("--out", type=Path, required=True, help="directory for the figures and table.md")
    draw.add_argument("--format", choices=FORMATS, default="png", help="figure format (default png; 300 dpi)")
    draw.set_defaults(handler=figures_command)


def _number(kind: type[NumberT], flag: str) -> Callable[[str], NumberT]:
    """An argparse type: ``kind(text)``, or one line naming the flag (ranges are checked with the grid)."""

    def parse(text: str) -> NumberT:
        try:
            return kind(text)
        except ValueError:
            expected = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected {expected}") from None

    return parse


FLAGS = {"planners": "--planners", "maps": "--maps", "robots": "--robots", "rc": "--rc", "seeds": "--seeds",
         "comm_models": "--comm-models", "base_speeds": "--base-speeds", "coverage_target": "--coverage-target",
         "wall_limit": "--wall-limit"}  # fmt: skip


ONLY_WITH = (("figures", "--figures", "preset", "--preset"), ("format", "--format", "preset", "--preset"))
"""Sweep options that take effect only with another: given without it, they are refused, not ignored."""


def _grids(args: argparse.Namespace) -> list[Grid]:
    if args.preset and args.grid:
        raise ScenarioError("sweep: give a grid file or --preset, not both")
    for option, flag, needed, needed_flag in ONLY_WITH:
        if getattr(args, option) is not None and not getattr(args, needed):
            raise ScenarioError(f"sweep: {flag} {getattr(args, option)}: only takes effect with {needed_flag}")
    if args.address is not None and args.executor != "ray":
        raise ScenarioError(f"sweep: --address {args.address!r}: only takes effect with --executor ray")
    grids = preset_grids(args.preset) if args.preset else [load_grid(args.grid) if args.grid else Grid()]
    changes = {  # an empty value ("--robots ''") is refused, not taken for the flag's absence
        "planners": parse_list(args.planners, str, "--planners") if args.planners is not None else None,
        "maps": parse_list(args.maps, str, "--maps") if args.maps is not None else None,
        "robots": parse_list(args.robots, int, "--robots") if args.robots is not None else None,
        "rc": parse_list(args.rc, float, "--rc") if args.rc is not None else None,
        "seeds": parse_list(args.seeds, int, "--seeds") if args.seeds is not None else None,
        "comm_models": parse_list(args.comm_models, str, "--comm-models") if args.comm_models is not None else None,
        "base_speeds": parse_list(args.base_speeds, float, "--base-speeds") if args.base_speeds is not None else None,
        "coverage_target": args.coverage_target,
        "wall_limit": args.wall_limit,
    }
    if args.max_iterations is not None:
        if not 1 <= args.max_iterations <= MAX_ITERATIONS:
            raise ScenarioError(
                f"--max-iterations {args.max_iterations}: expected an integer from 1 to {MAX_ITERATIONS}")
        planners = changes["planners"] or tuple(p for grid in grids for p in grid.planners)
        changes["max_iterations"] = dict.fromkeys(planners, args.max_iterations)
    most = MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
    if args.workers is not None and not 1 <= args.workers <= most:
        raise ScenarioError(f"--workers {args.workers}: expected an integer from 1 to {most} "
                            f"({MAX_WORKERS_PER_CORE} per core)")  # fmt: skip
    return [with_overrides(grid, FLAGS, **changes) for grid in grids]


MAX_WORKERS_PER_CORE = 4
"""Most worker processes per core: each holds a whole run (a few hundred MB) in memory."""


def sweep_command(args: argparse.Namespace) -> int:
    """Run the sweep (and, for a preset, draw its figures); return the exit status.

    The whole grid is checked (every key's scenario built and validated) and the
    results table locked before the first run starts.
    """
    from packexplore.results import read_rows
    from packexplore.sweep import plan_tasks, sweep
    from sim.outputs import OutputLock, check_output

    grids = _grids(args)
    if args.out is None and not args.preset:
        raise ScenarioError("sweep: --out RESULTS.csv is required (or use --preset)")
    out = args.out or Path("results") / args.preset / "results.csv"
    tasks = plan_tasks(grids)
    inputs = [args.grid, *{Path(task["scenario"]) for task in tasks.values()}]
    check_output(out, "--out", (".csv", ".parquet"), inputs)
    if args.figures is not None and args.figures.exists() and not args.figures.is_dir():
        raise ScenarioError(f"--figures {str(args.figures)!r}: not a directory")
    executor = make_executor(args.executor, args.workers, args.address)
    began = time.perf_counter()
    with OutputLock(out, "--out"):
        try:
            report = sweep(tasks, out, executor, retry_errors=args.retry_errors, quiet=args.quiet)
        except KeyboardInterrupt:
            print(f"packexplore: interrupted by {interrupt.signal_name()}; {out} holds every finished run, "
                  "rerun to resume", file=sys.stderr)  # fmt: skip
            return interrupt.exit_status()
    print(f"{out}: {report.ran} runs in {time.perf_counter() - began:.0f} s ({report.failed} failed), "
          f"{report.skipped} already done, {report.total} in the sweep")  # fmt: skip
    if args.preset:
        from packexplore.figures import draw_figures

        for path in draw_figures(read_rows(out), args.figures or out.parent, args.format or "png"):
            print(f"wrote {path}")
    return 0


def figures_command(args: argparse.Namespace) -> int:
    """Draw the figures and the table; return the exit status."""
    from packexplore.figures import FIGURES, draw_figures
    from packexplore.results import read_rows
    from sim.outputs import check_output

    rows = read_rows(args.results)
    if args.out.exists() and not args.out.is_dir():
        raise ScenarioError(f"--out {str(args.out)!r}: not a directory; figures go into a folder")
    for name in (*(f"{stem}.{args.format}" for stem in FIGURES), "table.md"):
        check_output(args.out / name, "--out", (Path(name).suffix,), [args.results])
    for path in draw_figures(rows, args.out, args.format):
        print(f"wrote {path}")
    return 0
