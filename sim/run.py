"""``packexplore run``: one recorded episode with a progress bar and a summary."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from sim.loop import Episode, Progress
from sim.record import Recorder
from sim.scenario import Scenario, load_scenario
from sim.setup import prepare
from sim.summary import Summary

LOG_DIR = Path("logs")


def apply_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command-line flags applied (and re-validated)."""
    changes: dict[str, dict[str, object]] = {}
    if getattr(args, "map_path", None) is not None:
        # --map is relative to the working directory, not to the scenario file
        changes.setdefault("map", {})["path"] = str(Path(args.map_path).resolve())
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
    return scenario.replace(**changes) if changes else scenario  # type: ignore[arg-type]


def default_recording_path(scenario: Scenario) -> Path:
    """``logs/<scenario>-seed<S>.rrd``."""
    return LOG_DIR / f"{scenario.name}-seed{scenario.run.seed}.rrd"


def print_summary(summary: Summary, recording: Path | None) -> None:
    """The one-screen report at the end of a run."""
    levels = ", ".join(f"{level}: {it if it is not None else '-'}" for level, it in summary.iterations_to_coverage.items())
    nlp = summary.nlp
    median = f"{nlp.median_ms:.1f} ms" if nlp.median_ms is not None else "-"
    rows = [
        ("scenario", f"{summary.scenario}  (planner {summary.planner}, N={summary.robots}, "
                     f"R_c={summary.rc:g}, R_s={summary.rs:g}, seed {summary.seed})"),
        ("termination", f"{summary.termination} after {summary.iterations} iterations"),
        ("coverage", f"{summary.coverage_final:.3f}   iterations to coverage  {levels}"),
        ("connectivity", f"{summary.connectivity_violations} violations, min link margin {summary.min_link_margin:.2f}"),
        ("motion", f"sim time {summary.sim_time:.1f} s, path length {summary.path_length_total:.0f}, "
                   f"{summary.halts} halts, {summary.collisions} obstacle contacts"),
        ("trajectories", f"{nlp.solves} solves, {nlp.failures} failures, {nlp.fallbacks} fallbacks, median {median}"),
        ("wall time", f"{summary.wall_s:.1f} s"),
    ]  # fmt: skip
    for name, text in rows:
        print(f"{name:>13}  {text}")
    if recording is not None:
        print(f"\nview the run:  rerun {recording}")


def run_command(args: argparse.Namespace) -> int:
    """Run one episode as the CLI asked; return the exit status."""
    source = args.scenario or "paper-sparse (built in)"
    scenario = apply_overrides(load_scenario(args.scenario), args)
    setup = prepare(scenario, source)
    target = scenario.run.coverage_target
    bar = tqdm(total=round(100 * target), disable=args.quiet, unit="%", file=sys.stderr, mininterval=0.5,
               bar_format="{desc} {bar} {n}/{total}% coverage [{elapsed}]")  # fmt: skip

    def show(progress: Progress) -> None:
        bar.set_description(f"iteration {progress.iteration:>4}", refresh=False)
        bar.update(min(round(100 * progress.coverage), bar.total) - bar.n)

    episode = Episode(setup, on_progress=show)  # validates the run before any file is written
    recording = None if args.no_record else (args.out or default_recording_path(scenario))
    if recording is not None:
        episode.recorder = Recorder(recording, f"{scenario.name}:{scenario.run.seed}", scenario.pack.radius)
    interrupted = False
    try:
        episode.run()
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        if episode.recorder is not None:
            episode.recorder.close()
        if args.summary:
            episode.summary.write(args.summary)
    if interrupted:
        where = f"; {recording} holds every step up to here" if recording else ""
        print(f"packexplore: interrupted at iteration {episode.summary.iterations}{where}", file=sys.stderr)
        return 130
    if not args.quiet:
        print_summary(episode.summary, recording)
    return 0
