"""The recording's physics-step path: what ``Recorder.physics_step`` and the flushes cost.

    python -m bench record [--repeats R]

Replays the load of the default run (5 robots, 14,921 physics steps, a flush every
126 steps, i.e. 118 iterations; the pack drifts inside a 30-unit box, so nearly every
pair is a link) through :class:`sim.record.Recorder` into a temporary file, and prints
the medians over the repeats of: the thread CPU time of ``physics_step`` (the hot
path) per step, of the flushes and the close (where the columns are built and sent),
and the process CPU time of the whole replay, which includes rerun's own threads.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from core.comm import DiscModel
from sim.record import Recorder
from sim.world import World

STEPS, ROBOTS, STEPS_PER_FLUSH, COMM_RANGE = 14921, 5, 126, 35.0


def _replay(positions: list[np.ndarray], edges: list[np.ndarray], folder: Path) -> tuple[float, float, float]:
    recorder = Recorder(folder / "replay.rrd", "replay", 1.5)
    recorder.start("", World(64, 64, ()), ROBOTS)
    hot = sending = 0.0
    began = time.process_time()
    for step in range(STEPS):
        start = time.thread_time()
        recorder.physics_step(step, 0.05 * step, positions[step], edges[step], 0.5)
        hot += time.thread_time() - start
        if step % STEPS_PER_FLUSH == STEPS_PER_FLUSH - 1:
            start = time.thread_time()
            recorder.flush()
            sending += time.thread_time() - start
    start = time.thread_time()
    recorder.close()
    sending += time.thread_time() - start
    return hot, sending, time.process_time() - began


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench record")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        raise ValueError(f"--repeats {args.repeats}: expected an integer >= 1")
    rng = np.random.default_rng(0)
    positions = [np.full((ROBOTS, 2), 40.0)]
    for _ in range(STEPS - 1):
        positions.append(np.clip(positions[-1] + rng.normal(0.0, 0.3, (ROBOTS, 2)), 25.0, 55.0))
    edges = [DiscModel(COMM_RANGE).links(at) for at in positions]
    rows = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as folder:
            rows.append(_replay(positions, edges, Path(folder)))
    hot, sending, total = (statistics.median(column) for column in zip(*rows, strict=True))
    print(f"{STEPS} physics steps of {ROBOTS} robots, {STEPS // STEPS_PER_FLUSH} flushes, median of {args.repeats}:")
    print(f"  physics_step      {1e6 * hot / STEPS:6.2f} us/step ({1e3 * hot:.0f} ms)")
    print(f"  flushes and close {1e3 * sending:6.0f} ms")
    print(f"  process CPU       {1e3 * total:6.0f} ms")
    return 0
