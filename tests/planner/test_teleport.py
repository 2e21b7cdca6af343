"""End to end without physics or trajectories: the planner alone explores ``paper-sparse``.

Robots jump along their planned paths and scan with the real lidar at the end. The
planner treats unknown space as free, so a path may run into an obstacle nobody has
seen yet; the jump then stops the whole pack just before it, as the run loop's guard
does, and the next plan starts from there. The test checks the issue's "done when": 90%
coverage, with every tree link in range at every plan's targets, and at its start
whenever the robots stand where the previous plan put them (after a stop, within
the transit range; a convoy move, planner/convoy.py, may hold a link that long too).
"""

from __future__ import annotations

import numpy as np
import pytest

from core.polyline import path_length, point_along
from core.types import Points2D
from planner.belief import BeliefMap
from planner.interface import make_planner
from planner.spec import PackSpec
from sim.coverage import Coverage
from sim.physics import Physics
from sim.scenario import load_scenario
from sim.sensing import Lidar
from sim.setup import prepare
from sim.world import World

MAX_ITERATIONS = 200


def jump(world: World, paths: list[Points2D], radius: float) -> Points2D:
    """Every robot moves along its path on the synchronous schedule (the same fraction of
    its path at every moment); if one would run into a true obstacle, all stop at the
    last half-unit sample before it, as the run loop's guard stops them all at once."""
    lengths = np.array([path_length(path) for path in paths])
    fractions = np.linspace(0.0, 1.0, int(np.ceil(lengths.max(initial=0.0) / 0.5)) + 2)
    stop = 1.0
    for path, length in zip(paths, lengths, strict=True):
        samples = np.array([point_along(path, f * length)[0] for f in fractions])
        blocked = np.flatnonzero(world.clearance(samples) < radius + 0.25)
        if len(blocked):
            stop = min(stop, fractions[max(blocked[0] - 1, 0)])
    return np.array([point_along(path, stop * length)[0] for path, length in zip(paths, lengths, strict=True)])


def test_paper_sparse_reaches_ninety_percent_with_every_link_in_range() -> None:
    scenario = load_scenario("paper-sparse")
    setup = prepare(scenario)
    physics = Physics(setup.world, setup.starts, scenario.pack.radius, scenario.pack.max_speed, scenario.run.physics_dt)
    lidar = Lidar(physics.space, scenario.sensing.range, scenario.sensing.ray_count)
    spec = PackSpec(scenario.comm.range, scenario.sensing.range, scenario.pack.radius)
    planner = make_planner("pack", scenario.planner, spec, np.random.default_rng(scenario.run.seed))
    coverage = Coverage(setup.world, setup.starts)
    belief = BeliefMap.empty(setup.world.width, setup.world.height)
    positions = setup.starts.copy()
    on_plan = True  # the robots stand where the previous plan put them
    modes, stopped = set(), 0
    for iteration in range(MAX_ITERATIONS):  # noqa: B007 (the count is reported after the loop)
        belief.apply_scan(lidar.scan(positions))
        if coverage.of(belief) >= 0.9:
            break
        plan = planner.plan(belief, positions)
        modes.add(plan.mode)
        assert plan.termination is None, f"stopped at {coverage.of(belief):.1%}: {plan.termination}"
        # A convoy move holds each link within its path gap, up to the transit range (and a
        # plan after it, or after a stop short of the targets, may keep such a link).
        transit = scenario.comm.range * (1 - scenario.planner.transit_margin)
        assert plan.link_range <= transit + 1e-6
        edges = plan.tree_edges
        at_targets = np.linalg.norm(plan.targets[edges[:, 0]] - plan.targets[edges[:, 1]], axis=1)
        assert at_targets.max(initial=0.0) <= plan.link_range + 1e-6
        if on_plan:
            at_start = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
            assert at_start.max(initial=0.0) <= plan.link_range + 1e-6
        positions = jump(setup.world, plan.paths, scenario.pack.radius)
        on_plan = bool(np.allclose(positions, plan.targets))
        stopped += int(not on_plan)
    else:
        pytest.fail(f"coverage {coverage.of(belief):.1%} after {MAX_ITERATIONS} iterations")
    print(
        f"\npaper-sparse: 90% coverage after {iteration} iterations, modes {sorted(modes)}, "
        f"{stopped} iterations in which an unseen obstacle stopped a robot"
    )
