"""Where a run's CPU time goes: timers around each part of the loop.

    python -m bench split [SCENARIO] [--robots N] [--coverage C] [--record]

Runs one scenario (the default one if none is named) with a CPU-time accumulator
wrapped around the planner, trajectory optimisation and check, physics, lidar,
belief update, monitor, links, execution guard and recording, and prints each part's
seconds and share of the process's CPU time. CPU time rather than wall time, so
that a loaded machine distorts the shares less; cProfile gives the same ranking but
inflates the many small Python calls.
"""

from __future__ import annotations

import argparse
import functools
import tempfile
import time
from pathlib import Path
from typing import Any


def _timed(owner: Any, name: str, label: str, totals: dict[str, float]) -> None:
    original = getattr(owner, name)

    @functools.wraps(original)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        began = time.process_time()
        try:
            return original(*args, **kwargs)
        finally:
            totals[label] = totals.get(label, 0.0) + time.process_time() - began

    setattr(owner, name, wrapper)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench split")
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--robots", type=int)
    parser.add_argument("--coverage", type=float)
    parser.add_argument("--record", action="store_true")
    args = parser.parse_args(argv)

    import planner.belief as belief
    import sim.coverage as coverage
    import sim.loop as loop
    import sim.monitor as monitor
    import sim.physics as physics
    import sim.record as record
    import sim.sensing as sensing
    import sim.tracking as tracking
    from sim.scenario import load_scenario
    from sim.setup import prepare

    totals: dict[str, float] = {}
    parts = [
        (tracking, "plan_motion", "trajectory optimisation"), (tracking, "check_trajectory", "trajectory check"),
        (physics.Physics, "step", "physics"), (sensing.Lidar, "scan", "lidar"),
        (belief.BeliefMap, "apply_scan", "belief update"), (monitor.ConnectivityMonitor, "observe", "monitor"),
        (tracking.Tracker, "vertex_links", "links"), (tracking.Tracker, "blocked_robot", "execution guard"),
        (coverage.Coverage, "of", "coverage"),
    ] + [(record.Recorder, name, "recording") for name in ("physics_step", "iteration", "plan", "flush", "event",
                                                             "nlp_ms", "start", "close")]  # fmt: skip
    if hasattr(tracking, "pair_distances"):
        parts.append((tracking, "pair_distances", "pair distances"))
    for owner, name, label in parts:
        _timed(owner, name, label, totals)
    scenario = load_scenario(args.scenario)
    changes: dict[str, dict[str, object]] = {}
    if args.robots is not None:
        changes["pack"] = {"count": args.robots}
    if args.coverage is not None:
        changes["run"] = {"coverage_target": args.coverage}
    if changes:
        scenario = scenario.replace(**changes)  # type: ignore[arg-type]
    began, wall = time.process_time(), time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        recorder = None
        if args.record:
            recorder = record.Recorder(Path(folder) / "run.rrd", scenario.name, scenario.pack.radius)
        episode = loop.Episode(prepare(scenario), recorder)
        _timed(episode.planner, "plan", "planner", totals)
        summary = episode.run()
        if recorder is not None:
            recorder.close()
    total = time.process_time() - began
    print(f"{scenario.name}, {scenario.pack.count} robots, {summary.iterations} iterations, coverage "
          f"{summary.coverage_final:.3f}: {total:.2f} s CPU, {time.perf_counter() - wall:.2f} s wall")
    for label, seconds in sorted(totals.items(), key=lambda item: -item[1]):
        print(f"  {label:<24} {seconds:7.2f} s {100 * seconds / total:5.1f} %")
    print(f"  {'the rest':<24} {total - sum(totals.values()):7.2f} s")
    return 0
