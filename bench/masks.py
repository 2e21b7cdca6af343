"""What the per-robot explored masks (sim/metrics.py) cost in the full loop.

    python -m bench masks [--pairs K]    # K alternating runs with the masks off and on (default 4)

Runs ``bench episode --quick``'s recorded default-scenario run with the masks switched off
(``ExplorationMetrics.apply_scan`` a no-op; the summary's per-robot fields are then
meaningless) and on, alternately in one process, and prints the median wall and CPU
seconds of each and their difference. Both give the same iterations: the masks never
change a run.
"""

from __future__ import annotations

import argparse
import statistics

from bench.episode import _run
from sim.metrics import ExplorationMetrics


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench masks")
    parser.add_argument("--pairs", type=int, default=4, help="alternating runs with the masks off and on")
    pairs = parser.parse_args(argv).pairs
    if pairs < 1:
        raise ValueError(f"--pairs {pairs}: expected an integer >= 1")
    real = ExplorationMetrics.apply_scan
    samples: dict[str, list[tuple[float, float]]] = {"off": [], "on": []}
    iterations = set()
    try:
        for _ in range(pairs):
            for mode in ("off", "on"):
                ExplorationMetrics.apply_scan = real if mode == "on" else (lambda self, scan: None)
                summary, wall, cpu = _run(None, record=True)
                samples[mode].append((wall, cpu))
                iterations.add(summary.iterations)
                print(f"masks {mode:>3}: {wall:.1f} s wall, {cpu:.2f} s CPU, {summary.iterations} iterations",
                      flush=True)  # fmt: skip
    finally:
        ExplorationMetrics.apply_scan = real
    medians = {mode: (statistics.median(w for w, _ in runs), statistics.median(c for _, c in runs))
               for mode, runs in samples.items()}  # fmt: skip
    (off_wall, off_cpu), (on_wall, on_cpu) = medians["off"], medians["on"]
    print(f"median over {pairs} pairs: off {off_wall:.1f} s wall / {off_cpu:.2f} s CPU, on {on_wall:.1f} s / "
          f"{on_cpu:.2f} s CPU: the masks add {on_cpu - off_cpu:+.2f} s CPU ({on_cpu / off_cpu - 1:+.0%}); "
          f"iterations {sorted(iterations)}")  # fmt: skip
    return 0
