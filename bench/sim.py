"""Simulation-core speed: one scan, one belief update, one physics step, for 14 robots.

    python -m bench sim

Targets (issue 2): scan <= 10 ms, belief update <= 5 ms, physics step <= 0.2 ms;
(issue 14) the connectivity monitor <= 20 us per physics step for 14 robots.
The belief row is the first scan into an empty map, the costliest case (every ray
crosses unknown cells); ``python -m bench irsim`` measures the steady state.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import minimum_spanning_tree

from bench._timing import median_ms
from core.comm import DiscModel
from planner.belief import UNKNOWN, BeliefMap
from sim.config import PackConfig, SensingConfig, WorldConfig
from sim.connectivity import pair_distances
from sim.monitor import ConnectivityMonitor
from sim.physics import Physics
from sim.sensing import Lidar
from sim.setup import build_world, default_formation


def _scipy_bottleneck(positions: np.ndarray, distances: np.ndarray) -> float:
    """The monitor's bottleneck edge as computed before issue 14: a sparse matrix and scipy's MST."""
    count = len(positions)
    graph = csr_matrix((np.maximum(distances, 1e-12), np.triu_indices(count, k=1)), shape=(count, count))
    return float(minimum_spanning_tree(graph).data.max())


def main(argv: list[str]) -> int:
    world = build_world(WorldConfig(generator="dense"))
    pack = PackConfig(count=14)
    starts = default_formation(pack, (60.0, 60.0))
    sensing = SensingConfig(range=20.0)
    physics = Physics(world, starts, pack.radius, pack.max_speed, dt=0.05)
    lidar = Lidar(physics.space, sensing.range, sensing.ray_count)
    scan = lidar.scan(starts)
    belief = BeliefMap.empty(world.width, world.height)
    # One scan first, then back to all-unknown: copies share the scratch buffers it left,
    # as a run's belief reuses them from scan to scan.
    belief.apply_scan(scan)
    belief.cells[:] = UNKNOWN
    belief.cells_changed()
    velocities = np.tile([1.0, 0.5], (14, 1))
    monitor = ConnectivityMonitor(DiscModel(35.0))
    spread = starts + np.random.default_rng(0).uniform(-15, 15, size=starts.shape)
    distances = pair_distances(spread)

    rows = [
        (f"scan, 14 robots x {sensing.ray_count} rays", median_ms(lambda: lidar.scan(starts)), 10.0),
        ("belief update from that scan", median_ms(lambda: belief.copy().apply_scan(scan)), 5.0),
        ("belief copy alone (subtract)", median_ms(belief.copy), None),
        ("physics step, 14 robots", median_ms(lambda: physics.step(velocities), repeats=200), 0.2),
        # The loop computes the distances once per step and shares them with the recorded links.
        ("pairwise distances, 14 robots", median_ms(lambda: pair_distances(spread), repeats=500), None),
        ("monitor (bottleneck edge) on them", median_ms(lambda: monitor.observe(spread, distances), repeats=500), 0.02),
        ("  the scipy MST it replaced", median_ms(lambda: _scipy_bottleneck(spread, distances), repeats=500), None),
    ]
    # A pack drifting 0.05 per step (one physics step at 1 unit/s): the tree is reused until it changes.
    walk = [spread + offset for offset in np.cumsum(np.random.default_rng(1).uniform(-0.05, 0.05, (2000, 14, 2)), 0)]
    walk_distances = [pair_distances(at) for at in walk]
    drifting = ConnectivityMonitor(DiscModel(35.0))
    began = time.perf_counter()
    for at, between in zip(walk, walk_distances, strict=True):
        drifting.observe(at, between)
    rows.append(("monitor along a 2000-step drift (mean)", (time.perf_counter() - began) / len(walk) * 1e3, 0.02))
    print(f"{'what':<40} {'median ms':>10} {'target':>8}")
    for name, value, target in rows:
        print(f"{name:<40} {value:>10.3f} {'' if target is None else f'<= {target:g}':>8}")
    return 0
