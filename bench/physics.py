"""Ways to drive the robots in pymunk: cost per step against how deep robots sink into walls.

    python -m bench physics [WORLD.json] [--steps 2000]

On the ir-sim workload world (``bench/README.md``; a generated paper-dense map if
none is given), 14 robots random-walk at full speed and bounce off obstacles. Each
variant reports the CPU time of the stepping alone and the deepest overlap of a
robot with an obstacle, against the bound ``max_speed * dt / substeps`` that the
tests assert for the velocity callbacks:

- ``callback``: :class:`sim.physics.Physics` as used (the command applied inside
  ``body.velocity_func``), 4 substeps, and 2 and 1 substeps;
- ``direct``: pymunk's default ``velocity_func`` and ``body.velocity`` set before
  every substep, which skips a Python callback per robot and substep.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pymunk

from sim.config import WorldConfig
from sim.physics import Physics
from sim.setup import build_world
from sim.world import World

SPEED, DT, RADIUS = 5.0, 0.1, 2.0


def drive(world: World, starts: np.ndarray, direct: bool, substeps: int, steps: int) -> tuple[float, float]:
    """CPU milliseconds per step of the stepping, and the deepest overlap seen [map units]."""
    physics = Physics(world, starts, RADIUS, SPEED, DT, substeps)
    if direct:
        for body in physics.bodies:
            body.velocity_func = pymunk.Body.update_velocity
    rng = np.random.default_rng(0)
    headings = rng.uniform(0, 2 * np.pi, len(starts))
    previous = physics.positions
    stepping = deepest = 0.0
    for _ in range(steps):
        velocities = SPEED * np.column_stack([np.cos(headings), np.sin(headings)])
        began = time.process_time()
        if direct:
            commands = [(float(vx), float(vy)) for vx, vy in velocities]
            for _substep in range(substeps):
                for body, command in zip(physics.bodies, commands, strict=True):
                    body.velocity = command
                physics.space.step(DT / substeps)
            positions = physics.positions
        else:
            positions = physics.step(velocities)
        stepping += time.process_time() - began
        blocked = np.linalg.norm(positions - previous, axis=1) < 0.5 * SPEED * DT
        headings[blocked] = rng.uniform(0, 2 * np.pi, int(blocked.sum()))
        previous = positions
        deepest = max(deepest, float((RADIUS - world.clearance(positions)).max()))
    return 1e3 * stepping / steps, deepest


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench physics")
    parser.add_argument("world", type=Path, nargs="?", help="world.json of the ir-sim workload")
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args(argv)
    if args.world is not None:
        data = json.loads(args.world.read_text())
        world = World.from_vertices(int(data["width"]), int(data["height"]), data["obstacles"])
        starts = np.asarray(data["robots"], dtype=float)
    else:
        world = build_world(WorldConfig(generator="dense"))
        starts = 28.0 + 8.0 * np.array([(i % 4, i // 4) for i in range(14)], dtype=float)
    print(f"{'variant':<22} {'CPU ms/step':>12} {'deepest overlap':>16} {'bound':>7}")
    for name, direct, substeps in (("callback, 4 substeps", False, 4), ("direct, 4 substeps", True, 4),
                                   ("callback, 2 substeps", False, 2), ("callback, 1 substep", False, 1)):  # fmt: skip
        milliseconds, deepest = drive(world, starts, direct, substeps, args.steps)
        print(f"{name:<22} {milliseconds:>12.3f} {deepest:>16.3f} {SPEED * DT / substeps:>7.3f}", flush=True)
    return 0
