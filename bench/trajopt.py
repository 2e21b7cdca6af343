"""Solve-time medians of trajopt: N = 2, 5, 10, 14, straight and 3-segment moves.

Run as ``python -m bench trajopt [--repeats R]``. Each row solves one random pack
move (``trajopt.random_problems``) with the NLP already built; it prints the
median wall time of ``plan_motion`` per method, the arrival time T and the method
that answered, then the cold-vs-warm re-solve of a slightly moved 14 x 3 problem.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from bench._timing import median_ms
from trajopt import MotionPlan, TrajOptConfig, plan_motion
from trajopt.random_problems import PackMove, random_move

LIMITS = dict(transit_range=35.0, max_speed=1.0, min_separation=2.0)
METHODS = {
    "straight (eqs. 1-4)": TrajOptConfig(),
    "joint": TrajOptConfig(method="joint", use_straight=False),
    "decomposed": TrajOptConfig(method="decomposed", use_straight=False),
}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench trajopt")
    parser.add_argument("--repeats", type=int, default=20, help="timed solves per row")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        raise ValueError(f"--repeats {args.repeats}: expected an integer >= 1")
    rng = np.random.default_rng(args.seed)

    print(f"{'N':>3} {'seg':>3} {'method':<20} {'median ms':>10} {'T [s]':>9}  answered by")
    for segments in (1, 3):
        for robots in (2, 5, 10, 14):
            move = random_move(robots, segments, rng)
            for name, config in METHODS.items():
                if segments > 1 and name.startswith("straight"):
                    continue

                def run(config: TrajOptConfig = config, move: PackMove = move) -> MotionPlan:
                    return plan_motion(move.starts, move.paths, move.tree_edges, **LIMITS, config=config)

                plan = run()
                milliseconds = median_ms(run, repeats=args.repeats, warmup=2)
                print(f"{robots:>3} {segments:>3} {name:<20} {milliseconds:>10.2f} "
                      f"{plan.trajectory.duration:>9.2f}  {plan.method}")

    # ---- cold vs warm: re-solve after every target moved by (0.3, 0.3) ----
    move = random_move(14, 3, rng)
    nudged = [np.vstack([path[:-1], path[-1] + 0.3]) for path in move.paths]
    config = METHODS["joint"]
    first = plan_motion(move.starts, move.paths, move.tree_edges, **LIMITS, config=config)
    cold = median_ms(lambda: plan_motion(move.starts, nudged, move.tree_edges, **LIMITS, config=config),
                     repeats=args.repeats, warmup=2)
    warm = median_ms(lambda: plan_motion(move.starts, nudged, move.tree_edges, **LIMITS, config=config,
                                         warm_start=first), repeats=args.repeats, warmup=2)
    print(f"14 x 3 re-solve of a nudged problem: cold {cold:.2f} ms, warm {warm:.2f} ms (median)")
    return 0
