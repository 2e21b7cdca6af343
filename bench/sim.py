"""Simulation-core speed: one scan, one belief update, one physics step, for 14 robots.

    python -m bench sim

Targets (issue 2): scan <= 10 ms, belief update <= 5 ms, physics step <= 0.2 ms.
"""

from __future__ import annotations

import numpy as np

from bench._timing import median_ms
from planner.belief import BeliefMap
from sim.config import PackConfig, SensingConfig, WorldConfig
from sim.physics import Physics
from sim.sensing import Lidar
from sim.setup import build_world, default_formation


def main(argv: list[str]) -> int:
    world = build_world(WorldConfig(generator="dense"))
    pack = PackConfig(count=14)
    starts = default_formation(pack, (60.0, 60.0))
    sensing = SensingConfig(range=20.0)
    physics = Physics(world, starts, pack.radius, pack.max_speed, dt=0.05)
    lidar = Lidar(physics.space, sensing.range, sensing.ray_count)
    scan = lidar.scan(starts)
    belief = BeliefMap.empty(world.width, world.height)
    velocities = np.tile([1.0, 0.5], (14, 1))

    rows = [
        (f"scan, 14 robots x {sensing.ray_count} rays", median_ms(lambda: lidar.scan(starts)), 10.0),
        ("belief update from that scan", median_ms(lambda: belief.copy().apply_scan(scan)), 5.0),
        ("belief copy alone (subtract)", median_ms(belief.copy), None),
        ("physics step, 14 robots", median_ms(lambda: physics.step(velocities), repeats=200), 0.2),
    ]
    print(f"{'what':<40} {'median ms':>10} {'target':>8}")
    for name, value, target in rows:
        print(f"{name:<40} {value:>10.3f} {'' if target is None else f'<= {target:g}':>8}")
    return 0
