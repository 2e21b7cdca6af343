"""How the cost of a run grows with the map and the pack.

    python -m bench scaling [--sizes 512,1024,2048] [--counts 2,5,14] [--iterations 15]

For every map size S and pack size N, a fresh process runs the first ``--iterations``
planning iterations of ``paper-dense`` scaled to S x S (the generator's obstacle count
grows with the area, so the density stays the paper's) without recording. It prints
the build time (world, coverage mask, physics), the median wall and CPU time of one
iteration (sense, plan, trajectory, physics until the next plan), where a run's
iterations spend their time, and the process's peak resident memory. Each cell runs
in its own process so that peak memory is that cell's alone.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

DENSE_OBSTACLES_PER_AREA = 70 / 512**2
"""paper-dense's 70 obstacles on 512 x 512."""


def one_cell(size: int, count: int, iterations: int) -> dict[str, float]:
    """Run one (size, count) cell in this process; return its figures."""
    from sim.loop import Episode, Progress
    from sim.scenario import load_scenario
    from sim.setup import prepare

    scenario = load_scenario("paper-dense").replace(
        map={"width": size, "height": size, "obstacles": round(DENSE_OBSTACLES_PER_AREA * size * size)},
        pack={"count": count},
        run={"max_iterations": iterations, "coverage_target": 1.0},
    )
    began = time.perf_counter()
    episode = Episode(prepare(scenario))
    built = time.perf_counter() - began
    wall: list[float] = []
    cpu: list[float] = []
    marks = [time.perf_counter(), time.process_time()]

    def tick(progress: Progress) -> None:
        now = [time.perf_counter(), time.process_time()]
        if progress.iteration > 0:
            wall.append(now[0] - marks[0])
            cpu.append(now[1] - marks[1])
        marks[:] = now

    episode.on_progress = tick
    summary = episode.run()
    return {
        "size": size, "robots": count, "iterations": summary.iterations, "build_s": built,
        "wall_ms": 1e3 * statistics.median(wall) if wall else float("nan"),
        "cpu_ms": 1e3 * statistics.median(cpu) if cpu else float("nan"),
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }  # fmt: skip


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench scaling")
    parser.add_argument("--sizes", default="512,1024,2048")
    parser.add_argument("--counts", default="2,5,14")
    parser.add_argument("--iterations", type=int, default=15)
    parser.add_argument("--one", nargs=2, type=int, metavar=("SIZE", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(one_cell(args.one[0], args.one[1], args.iterations)))
        return 0
    print(f"first {args.iterations} iterations of paper-dense scaled to S x S, no recording")
    print(f"{'S':>5} {'N':>3} {'build [s]':>10} {'iteration wall [ms]':>20} {'CPU [ms]':>9} {'peak RSS [MiB]':>15}")
    for size in _positive_ints("--sizes", args.sizes):
        for count in _positive_ints("--counts", args.counts):
            child = subprocess.run(
                [sys.executable, "-m", "bench", "scaling", "--one", str(size), str(count),
                 "--iterations", str(args.iterations)],
                capture_output=True, text=True, check=True,
            )  # fmt: skip
            cell = json.loads(child.stdout.strip().splitlines()[-1])
            print(f"{size:>5} {count:>3} {cell['build_s']:>10.2f} {cell['wall_ms']:>20.1f} {cell['cpu_ms']:>9.1f} "
                  f"{cell['peak_mib']:>15.0f}", flush=True)  # fmt: skip
    return 0


def _positive_ints(flag: str, text: str) -> list[int]:
    try:
        values = [int(item) for item in text.split(",")]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise ValueError(f"{flag} {text!r}: expected integers >= 1, comma-separated")
    return values
