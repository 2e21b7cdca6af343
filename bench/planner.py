"""Planner speed: one planning iteration for N robots on a 512x512 belief map.

``python -m bench planner [--scenario paper-sparse] [--counts 2,5,7,10,14] [--repeats 15]``

For each pack size the pack first explores ``paper-sparse`` for a few iterations
(teleporting to its targets, sensing with the real lidar), so the belief holds the
thin, scattered obstacle outlines a lidar leaves. Then ``plan`` is timed from that
state with a fresh planner each call, so the roadmap of inflated obstacles is
rebuilt every time as it is in a run (the belief changes every iteration), and
again with the roadmap cached. The issue's budget is 100 ms median for 14 robots.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench._timing import median_ms
from planner.belief import BeliefMap
from planner.config import PackSpec
from planner.gain import VisibilityGain
from planner.pack import PackPlanner
from planner.paths import build_roadmap
from sim.physics import Physics
from sim.scenario import load_scenario
from sim.sensing import Lidar
from sim.setup import prepare


def explored_state(scenario_name: str, count: int, iterations: int) -> tuple[PackPlanner, BeliefMap, np.ndarray]:
    """A planner, belief and positions after ``iterations`` teleported planning rounds."""
    scenario = load_scenario(scenario_name).replace(pack={"count": count})
    setup = prepare(scenario)
    physics = Physics(setup.world, setup.starts, scenario.pack.radius, scenario.pack.max_speed, scenario.run.physics_dt)
    lidar = Lidar(physics.space, scenario.sensing.range, scenario.sensing.ray_count)
    spec = PackSpec(scenario.comm.range, scenario.sensing.range, scenario.pack.radius)
    planner = PackPlanner(scenario.planner, spec)
    belief = BeliefMap.empty(setup.world.width, setup.world.height)
    positions = setup.starts.copy()
    for _ in range(iterations):
        belief.apply_scan(lidar.scan(positions))
        positions = planner.plan(belief, positions).targets
    belief.apply_scan(lidar.scan(positions))
    return planner, belief, positions


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench planner")
    parser.add_argument("--scenario", default="paper-sparse")
    parser.add_argument("--counts", default="2,5,7,10,14")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--explore", type=int, default=20, help="teleported iterations before timing")
    args = parser.parse_args(argv)
    print(f"planner on {args.scenario}, after {args.explore} explored iterations; medians of {args.repeats}")
    print(f"{'N':>3} {'plan cold [ms]':>15} {'plan warm [ms]':>15} {'roadmap [ms]':>13} {'vertices':>9} {'known':>6}")
    for count in (int(c) for c in args.counts.split(",")):
        planner, belief, positions = explored_state(args.scenario, count, args.explore)
        config, spec = planner.config, planner.spec
        cold = median_ms(lambda: PackPlanner(config, spec).plan(belief, positions), args.repeats, 2)
        warm_planner = PackPlanner(config, spec)
        warm = median_ms(lambda: warm_planner.plan(belief, positions), args.repeats, 2)
        inflation = spec.robot_radius + config.clearance
        roadmap_ms = median_ms(
            lambda: build_roadmap(belief, inflation, spec.robot_radius, config.simplify_tolerance), args.repeats, 1
        )
        vertices = len(warm_planner.roadmap(belief).vertices)
        known = float(np.mean(belief.known))
        print(f"{count:>3} {cold:>15.1f} {warm:>15.1f} {roadmap_ms:>13.1f} {vertices:>9} {known:>6.2f}")
    belief = BeliefMap.empty(512, 512)
    rng = np.random.default_rng(0)
    gain = VisibilityGain(belief, 20.0)
    points = rng.uniform(30, 480, size=(12, 2))
    print(f"visibility gain of 12 candidates: {median_ms(lambda: gain(points), 50, 3):.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(__import__("sys").argv[1:]))
