"""Planner speed: one planning iteration for N robots on a 512x512 belief map.

``python -m bench planner [--scenario paper-sparse] [--counts 2,5,7,10,14] [--iterations 40]``

Each pack size runs the real episode loop (physics, trajectories, sensing on the way)
for ``--iterations`` planning rounds, and every ``plan`` call is timed. The belief
then holds what a run really holds: thin, scattered lidar outlines, robots stopped by
the execution guard. The median and the 90th percentile are printed, and the median
CPU time of the process per call, which a loaded machine inflates less. The issue's
budget is 100 ms median for 14 robots.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench._timing import median_ms
from planner.belief import FREE, OCCUPIED, BeliefMap
from planner.gain import VisibilityGain
from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare


def plan_times(scenario_name: str, count: int, iterations: int, cpu: list[float] | None = None) -> list[float]:
    """Wall milliseconds of every ``plan`` call in ``iterations`` rounds of a real run
    (and, into ``cpu`` if given, the CPU milliseconds of this process for each call)."""
    scenario = load_scenario(scenario_name).replace(pack={"count": count}, run={"max_iterations": iterations})
    episode = Episode(prepare(scenario))
    planner = episode.planner
    plan = planner.plan
    times: list[float] = []

    def timed(belief, positions, *nodes):  # type: ignore[no-untyped-def]
        began, cpu_began = time.perf_counter(), time.process_time()
        result = plan(belief, positions, *nodes)
        times.append((time.perf_counter() - began) * 1e3)
        if cpu is not None:
            cpu.append((time.process_time() - cpu_began) * 1e3)
        return result

    planner.plan = timed  # type: ignore[method-assign]
    episode.run()
    return times


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench planner")
    parser.add_argument("--scenario", default="paper-sparse")
    parser.add_argument("--counts", default="2,5,7,10,14")
    parser.add_argument("--iterations", type=int, default=40)
    args = parser.parse_args(argv)
    print(f"plan() inside {args.iterations} iterations of a real run on {args.scenario}")
    print(f"{'N':>3} {'median [ms]':>12} {'p90 [ms]':>9} {'CPU median [ms]':>16} {'calls':>6}")
    for count in (int(c) for c in args.counts.split(",")):
        cpu: list[float] = []
        times = plan_times(args.scenario, count, args.iterations, cpu)
        print(f"{count:>3} {np.median(times):>12.1f} {np.percentile(times, 90):>9.1f} {np.median(cpu):>16.1f} "
              f"{len(times):>6}")  # fmt: skip
    belief = BeliefMap.empty(512, 512)
    rng = np.random.default_rng(0)
    gain = VisibilityGain(belief, 20.0)
    points = rng.uniform(30, 480, size=(12, 2))
    print(f"visibility gain of 12 candidates: {median_ms(lambda: gain(points), 50, 3):.2f} ms")
    # The same on a belief speckled with free and occupied cells (budget 5 ms; it was a test).
    belief.cells[rng.random((512, 512)) < 0.3] = FREE
    belief.cells[rng.random((512, 512)) < 0.02] = OCCUPIED
    speckled = VisibilityGain(belief, 20.0)
    print(f"  on a speckled belief: {median_ms(lambda: speckled(points), 50, 3):.2f} ms (budget 5 ms)")
    return 0
