"""End-to-end speed and quality of the pack planner in the full loop.

    python -m bench episode            # all four figures (about 5 minutes on 2 cores)
    python -m bench episode --quick    # the default-scenario timing only

1. The default scenario end to end, recording included, exactly as ``packexplore run``
   (to its coverage target, 0.99): wall seconds. Target <= 8 s.
2. 14 robots on ``paper-dense`` to 90 % coverage, no recording: wall seconds. Target <= 40 s.
3. One planning iteration (``plan``) for 14 robots on ``paper-dense``, median over the
   first 40 iterations of a real run. Target <= 40 ms.
4. Iterations to 90 % coverage for N = 3, 5, 10 on both paper maps.

Every run is deterministic, so the iteration counts are exact; wall times vary with
the machine's load, so the CPU seconds of this process are printed beside them.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.planner import plan_times
from sim.loop import Episode
from sim.record import Recorder
from sim.scenario import load_scenario
from sim.setup import prepare


def _run(name: str | None, robots: int | None = None, coverage: float | None = None, record: bool = False):
    scenario = load_scenario(name)
    changes: dict[str, dict[str, object]] = {}
    if robots is not None:
        changes["pack"] = {"count": robots}
    if coverage is not None:
        changes["run"] = {"coverage_target": coverage}
    if changes:
        scenario = scenario.replace(**changes)  # type: ignore[arg-type]
    began = time.perf_counter()
    cpu = time.process_time()
    setup = prepare(scenario)
    with tempfile.TemporaryDirectory() as folder:
        recorder = Recorder(Path(folder) / "run.rrd", scenario.name, scenario.pack.radius) if record else None
        summary = Episode(setup, recorder).run()
        if recorder is not None:
            recorder.close()
    return summary, time.perf_counter() - began, time.process_time() - cpu


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench episode")
    parser.add_argument("--quick", action="store_true", help="only the default scenario")
    quick = parser.parse_args(argv).quick
    summary, wall, cpu = _run(None, record=True)
    print(f"default scenario, recorded, to {summary.coverage_final:.3f} coverage ({summary.termination}): "
          f"{wall:.1f} s wall ({cpu:.1f} s CPU), {summary.iterations} iterations, "
          f"{summary.connectivity_violations} violations (target <= 8 s)")  # fmt: skip
    if quick:
        return 0
    summary, wall, cpu = _run("paper-dense", robots=14, coverage=0.9)
    print(f"14 robots on paper-dense to 90 %: {wall:.1f} s wall ({cpu:.1f} s CPU), {summary.iterations} iterations, "
          f"coverage {summary.coverage_final:.3f}, {summary.connectivity_violations} violations (target <= 40 s)")
    cpu_times: list[float] = []
    times = plan_times("paper-dense", 14, 40, cpu_times)
    print(f"planning iteration, 14 robots on paper-dense: {np.median(times):.1f} ms median "
          f"({np.median(cpu_times):.1f} ms CPU), p90 {np.percentile(times, 90):.1f} ms, {len(times)} calls "
          f"(target <= 40 ms)")
    print("\niterations to 90 % coverage (R_c 35, R_s 20)")
    print(f"{'map':<14}" + "".join(f"{f'N={n}':>8}" for n in (3, 5, 10)))
    for name in ("paper-sparse", "paper-dense"):
        cells = []
        for robots in (3, 5, 10):
            summary, _, _ = _run(name, robots=robots, coverage=0.9)
            reached = summary.iterations_to_coverage["0.9"]
            cells.append(str(reached) if reached is not None else f">{summary.iterations}")
            assert summary.connectivity_violations == 0
        print(f"{name:<14}" + "".join(f"{cell:>8}" for cell in cells))
    return 0
