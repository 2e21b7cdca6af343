"""Planner speed on a loaded machine: the same plan() calls replayed, fastest of several.

``python -m bench replan [--scenario paper-dense] [--counts 5,14] [--iterations 40] [--repeats 3]``

A real run records the inputs of each ``plan`` call (the belief's cells, the positions).
Then fresh planners replay those calls in order, ``--repeats`` times; planning is
deterministic, so every replay does the same work. Each call's CPU time is its least over
the replays, which drops most of what other jobs add, and the median over the calls is
printed (and the mean, which the few expensive iterations dominate). ``bench planner``
times the calls once, inside the run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planner.belief import BeliefMap
from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare


def replay_ms(scenario_name: str, count: int, iterations: int, repeats: int) -> np.ndarray:
    """``(repeats, calls)`` CPU milliseconds of every recorded ``plan`` call, per replay."""
    scenario = load_scenario(scenario_name).replace(pack={"count": count}, run={"max_iterations": iterations})
    episode = Episode(prepare(scenario))
    recorded: list[tuple[np.ndarray, np.ndarray, tuple]] = []
    plan = episode.planner.plan

    def recording(belief, positions, *nodes):  # type: ignore[no-untyped-def]
        recorded.append((belief.cells.copy(), np.array(positions, copy=True), nodes))
        return plan(belief, positions, *nodes)

    episode.planner.plan = recording  # type: ignore[method-assign]
    episode.run()
    times = np.zeros((repeats, len(recorded)))
    for replay in range(repeats):
        planner = Episode(prepare(scenario)).planner
        for call, (cells, positions, nodes) in enumerate(recorded):
            belief = BeliefMap(cells.copy())
            began = time.process_time()
            planner.plan(belief, positions, *nodes)
            times[replay, call] = (time.process_time() - began) * 1e3
    return times


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench replan")
    parser.add_argument("--scenario", default="paper-dense")
    parser.add_argument("--counts", default="5,14")
    parser.add_argument("--iterations", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"plan() calls of {args.iterations} iterations on {args.scenario}, replayed {args.repeats} times")
    print(f"{'N':>3} {'median of least CPU [ms]':>25} {'mean [ms]':>10} {'calls':>6}")
    for count in (int(c) for c in args.counts.split(",")):
        least = replay_ms(args.scenario, count, args.iterations, args.repeats).min(axis=0)
        print(f"{count:>3} {np.median(least):>25.1f} {least.mean():>10.1f} {len(least):>6}")
    return 0
