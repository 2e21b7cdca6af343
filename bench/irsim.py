"""packexplore on the ir-sim side-by-side lidar workload.

    python -m bench irsim WORLD.json [--steps 1000] [--runs 3] [--lidar fast|pymunk]

``WORLD.json`` is what the workload's ``world_gen.py`` writes: a 512x512 world with
30 convex polygons, 14 robots of radius 2, 126 beams of range 20, speed 5, dt 0.1.
Every step each robot is commanded ``speed`` along its heading, takes a new random
heading when it moved less than half a step (blocked), and every robot scans; the
scan goes into the belief map. This is the policy of ``irsim_bench.py``, driven
through packexplore's own ``Physics``, ``Lidar`` and ``BeliefMap``. ``--lidar pymunk``
runs the reference lidar (one ``segment_query_first`` per ray) instead.

How to run ir-sim beside it (a scratch venv; ir-sim is never a dependency)::

    python -m venv /tmp/irsim && /tmp/irsim/bin/pip install ir-sim
    cd WORKLOAD && /tmp/irsim/bin/python world_gen.py && /tmp/irsim/bin/python irsim_bench.py 1000 3
    python -m bench irsim WORKLOAD/world.json     # right after, on the same machine

Compare the two ``RESULT`` lines' ratio; absolute times drift on shared machines.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from planner.belief import BeliefMap
from sim.physics import Physics
from sim.sensing import Lidar
from sim.world import World


def one_run(data: dict, steps: int, seed: int, reference: bool) -> tuple[float, ...]:
    """Seconds of ``steps`` steps: wall, CPU, lidar and belief (wall, then CPU); and the mean hits per scan."""
    world = World.from_vertices(int(data["width"]), int(data["height"]), data["obstacles"])
    starts = np.asarray(data["robots"], dtype=float)
    speed, dt = float(data["speed"]), float(data["dt"])
    physics = Physics(world, starts, float(data["robot_radius"]), speed, dt)
    lidar = Lidar(physics.space, float(data["lidar_range"]), int(data["lidar_beams"]))
    scan = lidar.scan_reference if reference else lidar.scan
    belief = BeliefMap.empty(world.width, world.height)
    rng = np.random.default_rng(seed)
    headings = rng.uniform(0, 2 * np.pi, len(starts))
    previous = physics.positions
    lidar_s = belief_s = lidar_cpu = belief_cpu = 0.0
    hits = 0
    began, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        velocities = speed * np.column_stack([np.cos(headings), np.sin(headings)])
        positions = physics.step(velocities)
        blocked = np.linalg.norm(positions - previous, axis=1) < 0.5 * speed * dt
        headings[blocked] = rng.uniform(0, 2 * np.pi, int(blocked.sum()))
        previous = positions
        t0, c0 = time.perf_counter(), time.process_time()
        sweep = scan(positions)
        t1, c1 = time.perf_counter(), time.process_time()
        belief.apply_scan(sweep)
        t2, c2 = time.perf_counter(), time.process_time()
        lidar_s += t1 - t0
        belief_s += t2 - t1
        lidar_cpu += c1 - c0
        belief_cpu += c2 - c1
        hits += int(sweep.hits.sum())
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    return wall, cpu, lidar_s, belief_s, lidar_cpu, belief_cpu, hits / (steps * len(starts))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench irsim")
    parser.add_argument("world", type=Path, help="world.json written by the workload's world_gen.py")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--lidar", choices=("fast", "pymunk"), default="fast")
    args = parser.parse_args(argv)
    data = json.loads(args.world.read_text())
    missing = [key for key in ("width", "height", "obstacles") if not isinstance(data, dict) or key not in data]
    if missing:
        raise ValueError(f"{args.world}: not a world.json of the workload (no {', '.join(missing)})")
    results = []
    for run in range(args.runs):
        wall, cpu, lidar_s, belief_s, lidar_cpu, belief_cpu, hits = one_run(data, args.steps, 0, args.lidar == "pymunk")
        results.append((wall, cpu, lidar_s, belief_s, lidar_cpu, belief_cpu))
        print(f"run {run}: {1e3 * wall / args.steps:.3f} ms/step ({1e3 * cpu / args.steps:.3f} CPU), "
              f"lidar {1e3 * lidar_s / args.steps:.3f}, belief {1e3 * belief_s / args.steps:.3f}, "
              f"hits/scan {hits:.1f}", flush=True)  # fmt: skip
    total, cpu_ms, lidar_ms, belief_ms, lidar_cpu_ms, belief_cpu_ms = (
        1e3 * statistics.median(column) / args.steps for column in zip(*results, strict=True)
    )
    print(f"RESULT packexplore: median {total:.3f} ms/step, lidar {lidar_ms:.3f}, belief {belief_ms:.3f} "
          f"({args.lidar} lidar; CPU {cpu_ms:.3f} ms/step, lidar {lidar_cpu_ms:.3f}, belief {belief_cpu_ms:.3f})")
    return 0
