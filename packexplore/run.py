"""``packexplore run``: one recorded episode with a progress bar and a summary."""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
from pathlib import Path

from tqdm import tqdm

from sim import interrupt
from sim.loop import Episode, Progress
from sim.outputs import OutputError, OutputLock, check_output
from sim.record import Recorder, partial_path
from sim.scenario import Scenario, ScenarioError, load_scenario, resolve_path
from sim.setup import Setup, input_files, prepare
from sim.summary import Summary

LOG_DIR = Path("logs")


def apply_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command-line flags applied (and re-validated)."""
    changes: dict[str, dict[str, object]] = {}
    if getattr(args, "map_path", None) is not None:
        # --map is relative to the working directory, not to the scenario file
        changes.setdefault("map", {})["path"] = os.path.abspath(args.map_path)  # not resolve(): keep a link's name
    if args.robots is not None:
        changes.setdefault("pack", {})["count"] = args.robots
    if args.rc is not None:
        changes.setdefault("comm", {})["range"] = args.rc
    if args.rs is not None:
        changes.setdefault("sensing", {})["range"] = args.rs
    if args.seed is not None:
        changes.setdefault("run", {})["seed"] = args.seed
    if args.planner is not None:
        changes.setdefault("run", {})["planner"] = args.planner
    if not changes:
        return scenario
    flags = " ".join(f"--{flag} {getattr(args, attribute)}" for flag, attribute in OVERRIDE_FLAGS
                     if getattr(args, attribute, None) is not None)  # fmt: skip
    return scenario.replace(source=flags, **changes)


OVERRIDE_FLAGS = (("map", "map_path"), ("robots", "robots"), ("rc", "rc"), ("rs", "rs"), ("seed", "seed"),
                  ("planner", "planner"))  # fmt: skip
"""Flag -> argparse attribute of the scenario overrides, named in their errors."""


def default_recording_path(scenario: Scenario) -> Path:
    """``logs/<scenario>-seed<S>.rrd``, the name made safe: a name never leads out of ``logs/``."""
    safe = re.sub(r"[^A-Za-z0-9._+-]+", "_", scenario.name).lstrip(".") or "scenario"
    return LOG_DIR / f"{safe[:100]}-seed{scenario.run.seed}.rrd"


def print_summary(summary: Summary, recording: Path | None) -> None:
    """The one-screen report at the end of a run."""
    levels = ", ".join(f"{level}: {it if it is not None else '-'}"
                       for level, it in summary.iterations_to_coverage.items())
    nlp = summary.nlp
    median = f"{nlp.median_ms:.1f} ms" if nlp.median_ms is not None else "-"
    rows = [
        ("scenario", f"{summary.scenario}  (planner {summary.planner}, N={summary.robots}, "
                     f"R_c={summary.rc:g}, R_s={summary.rs:g}, seed {summary.seed})"),
        ("termination", f"{summary.termination} after {summary.iterations} iterations"),
        ("coverage", f"{summary.coverage_final:.3f}   iterations to coverage  {levels}"),
        ("connectivity", f"{summary.connectivity_violations} violations, "
                         f"min link margin {summary.min_link_margin:.2f}"),
        ("motion", f"sim time {summary.sim_time:.1f} s, path length {summary.path_length_total:.0f}, "
                   f"{summary.halts} halts, {summary.collisions} obstacle contacts"),
        ("metrics", _metrics_line(summary)),
        ("trajectories", f"{nlp.solves} solves, {nlp.failures} failures, {nlp.fallbacks} fallbacks, median {median}"),
        ("wall time", f"{summary.wall_s:.1f} s"),
    ]  # fmt: skip
    for name, text in rows:
        print(f"{name:>13}  {text}")
    if recording is not None:
        print(f"\nview the run:  rerun {recording}")


def _metrics_line(summary: Summary) -> str:
    """T_90, T_total, path to 90 %, overlap ratio and coverage spread (``sim/metrics.py``)."""

    def shown(value: float | None, form: str) -> str:
        return "-" if value is None else format(value, form)

    return (f"T_90 {shown(summary.t90_s, '.1f')} s, T_total {shown(summary.t_total_s, '.1f')} s, "
            f"path to 90 % {shown(summary.path_length_90, '.0f')}, overlap ratio "
            f"{shown(summary.overlap_ratio, '.2f')}, coverage std {shown(summary.coverage_std, '.3f')}")  # fmt: skip


def _inputs(args: argparse.Namespace, scenario: Scenario, source: str) -> list[Path]:
    """The files a run reads (its scenario and map file): no output may be one of them."""
    inputs = [resolve_path(args.scenario)] if args.scenario else []
    return [*inputs, *input_files(scenario.world, source)]


def run_command(args: argparse.Namespace) -> int:
    """Run one episode as the CLI asked; return the exit status.

    Every output is checked and locked before the run starts; the recording and the
    summary are written whole (see :mod:`sim.outputs`), also at Ctrl-C or SIGTERM.
    """
    if args.no_record and args.out is not None:
        raise ScenarioError(f"--out {str(args.out)!r} and --no-record: give one or the other")
    source = args.scenario or "paper-sparse (built in)"
    scenario = apply_overrides(load_scenario(args.scenario), args)
    setup = prepare(scenario, source)
    recording = None if args.no_record else (args.out or default_recording_path(scenario))
    inputs = _inputs(args, scenario, source)
    if recording is not None:
        check_output(recording, "--out", (".rrd",), inputs)
        # the recording streams to NAME.partial.rrd first: it must be writable as well
        check_output(partial_path(recording), f"--out {str(recording)!r}: its partial file", (".rrd",), inputs)
        inputs.append(partial_path(recording))
    if args.summary is not None:
        check_output(args.summary, "--summary", (".json",), [*inputs, recording])
    with contextlib.ExitStack() as locks:
        for path, flag in ((recording, "--out"), (args.summary, "--summary")):
            if path is not None:
                locks.enter_context(OutputLock(path, flag))
        return _run_locked(args, setup, recording)


def _run_locked(args: argparse.Namespace, setup: Setup, recording: Path | None) -> int:
    scenario = setup.scenario
    target = scenario.run.coverage_target
    total = round(100 * target)
    bar = tqdm(total=total, disable=args.quiet, unit="%", file=sys.stderr, mininterval=0.5,
               bar_format="{desc} {bar} {n}/{total}% coverage [{elapsed}]")  # fmt: skip

    def show(progress: Progress) -> None:
        bar.set_description(f"iteration {progress.iteration:>4}", refresh=False)
        bar.update(min(round(100 * progress.coverage), total) - bar.n)

    episode = Episode(setup, on_progress=show)
    interrupted, failures = False, list[str]()
    # From here a signal only stops the episode at its next step: closing the
    # recording and writing the summary are never cut short.
    with interrupt.deferred():
        try:
            if recording is not None:
                episode.recorder = Recorder(recording, scenario.to_toml(), scenario.pack.radius)
            episode.run()
        except KeyboardInterrupt:
            interrupted = True
        except OutputError as error:
            failures.append(str(error))
            episode.summary.termination = "recording failed"
        finally:
            bar.close()
            if episode.recorder is not None:
                try:
                    episode.recorder.close()
                except OutputError as error:
                    failures[:] = [str(error)]
            if args.summary:
                try:
                    episode.summary.write(args.summary)
                except OutputError as error:
                    failures.append(str(error))
    if failures:
        print(f"packexplore: error: {failures[0]}", file=sys.stderr)
        return 1
    if interrupted or interrupt.requested():
        where = f"; {recording} holds every step up to here" if recording else ""
        print(f"packexplore: interrupted at iteration {episode.summary.iterations} by {interrupt.signal_name()}{where}",
              file=sys.stderr)  # fmt: skip
        return interrupt.exit_status()
    if not args.quiet:
        print_summary(episode.summary, recording)
    return 0
