"""The baselines behind the planner seam: end to end, and the promises each one makes."""

from __future__ import annotations

import numpy as np
import pytest

import planner.baselines  # noqa: F401  (registers the baselines)
from core.comm import DiscModel, KnownSightModel
from planner.baselines.fixed_base import FixedBasePlanner
from planner.baselines.population import PopulationPlanner
from planner.belief import FREE, OCCUPIED, BeliefMap
from planner.config import PlannerConfig
from planner.graph import edge_lengths, is_connected
from planner.interface import known_planners
from planner.motion import links_hold
from planner.spec import PackSpec
from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare

BASELINES = ("population", "frontier", "fixed-base")


def _small(planner: str, **changes: dict) -> object:
    tables = {"map": {"width": 96, "height": 96, "generator": "sparse", "seed": 2}, "pack": {"count": 3},
              "run": {"planner": planner, "max_iterations": 25, "coverage_target": 0.95}}  # fmt: skip
    for table, values in changes.items():
        tables.setdefault(table, {}).update(values)
    return load_scenario("paper-sparse").replace(**tables)


def _watch(episode: Episode) -> list[tuple[np.ndarray, object]]:
    """Record (positions, plan) of every planning call."""
    seen: list[tuple[np.ndarray, object]] = []
    plan = episode.planner.plan

    def watched(belief: BeliefMap, positions: np.ndarray, external_nodes: tuple = ()) -> object:
        result = plan(belief, positions, external_nodes)
        seen.append((np.array(positions), result))
        return result

    episode.planner.plan = watched  # type: ignore[method-assign]
    return seen


def test_the_baselines_are_registered():
    assert set(BASELINES) <= set(known_planners())


@pytest.mark.parametrize("name", BASELINES)
def test_each_baseline_explores_a_small_map_end_to_end(name):
    episode = Episode(prepare(_small(name)))
    plans = _watch(episode)
    summary = episode.run()
    assert summary.planner == name
    assert summary.iterations >= 1 and len(plans) >= 1
    assert summary.coverage_final > 0.3
    assert summary.path_length_total > 0
    assert summary.collisions == 0
    for positions, plan in plans:
        assert plan.targets.shape == positions.shape
        for path, start in zip(plan.paths, positions, strict=True):
            np.testing.assert_allclose(path[0], start)


def test_population_never_executes_a_disconnected_member():
    episode = Episode(prepare(_small("population", run={"max_iterations": 60})))
    plans = _watch(episode)
    summary = episode.run()
    assert summary.connectivity_violations == 0
    assert episode.planner.invalid_members > 0  # the population did contain broken members
    for positions, plan in plans:
        assert is_connected(plan.targets, DiscModel(plan.link_range))
        assert len(plan.tree_edges) == len(positions) - 1
        assert np.all(edge_lengths(plan.targets, plan.tree_edges) <= plan.link_range + 1e-9)
        assert np.all(edge_lengths(positions, plan.tree_edges) <= plan.link_range + 1e-9)
        steps = np.linalg.norm(plan.targets - positions, axis=1)
        assert np.all((steps < 1e-9) | (np.abs(steps - 4.0) < 1e-9))  # one compass step or none


@pytest.mark.parametrize("seed", range(5))
def test_population_picks_a_connected_member_even_when_most_are_not(seed):
    spec = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
    planner = PopulationPlanner(PlannerConfig(), spec, np.random.default_rng(seed), members=200)
    belief = BeliefMap.empty(128, 128)
    belief.cells[40:90, 40:90] = 1  # a known free square, unknown around it
    # A straight chain with every link at the link range: any step apart breaks it.
    positions = np.array([[50.0, 64.0], [50.0 + planner.link_range, 64.0], [50.0 + 2 * planner.link_range, 64.0]])
    plan = planner.plan(belief, positions)
    assert planner.invalid_members > 0
    assert is_connected(plan.targets, DiscModel(planner.link_range + 1e-9))


def test_frontier_disconnects_on_a_map_built_to_make_it():
    # A long empty corridor, the pack in its middle: greedy assignment sends robots both ways.
    scenario = _small("frontier", map={"width": 320, "height": 40, "generator": "empty", "start": [160, 20]},
                      pack={"count": 2}, run={"max_iterations": 30})  # fmt: skip
    summary = Episode(prepare(scenario)).run()
    assert summary.connectivity_violations > 0
    assert summary.coverage_final > 0.5


def test_fixed_base_keeps_its_base_and_stays_within_reach_of_it():
    episode = Episode(prepare(_small("fixed-base", map={"generator": "empty", "width": 200, "height": 200},
                                     run={"max_iterations": 40})))  # fmt: skip
    plans = _watch(episode)
    summary = episode.run()
    (base,) = episode.external_nodes  # the run's base (sim/network.py), handed to the planner
    assert base.name == "base" and base.fixed
    np.testing.assert_allclose(base.position, episode.setup.starts.mean(axis=0))
    for positions, plan in plans:
        # The base is a node of the network: the plan's tree spans the pack and the base,
        # every link to it within the link range at the targets.
        count = len(positions)
        network = np.vstack([plan.targets, base.position])
        edges = np.vstack([plan.tree_edges, plan.external_edges])
        assert len(edges) == count and np.all(np.any(plan.external_edges == count, axis=1))
        assert np.all(edge_lengths(network, edges) <= plan.link_range + 1e-9)
        assert is_connected(network, DiscModel(plan.link_range + 1e-9))
    assert summary.coverage_final < 0.9  # the 200x200 map reaches past what a tethered pack can see


def _walled_belief() -> BeliefMap:
    """Known free west of x = 40 (unknown east: the frontier pulls east), a known wall
    two cells thick along y = 24..26 from x = 24 to 40."""
    belief = BeliefMap.empty(96, 64)
    belief.cells[:, :40] = FREE
    belief.cells[24:26, 24:40] = OCCUPIED
    return belief


@pytest.mark.parametrize("seed", range(6))
def test_population_under_line_of_sight_keeps_only_links_known_clear_throughout(seed):
    """Issue 15: robots at (20, 20) and (20, 30) see each other past the wall's end; a compass
    step east would put the wall between them at some instant. The population, planned with
    line of sight, executes only members whose tree link the belief's known-sight model keeps
    at every instant (the next test shows the disc's choice on the same draws does not)."""
    belief = _walled_belief()
    positions = np.array([[20.0, 20.0], [20.0, 30.0]])
    known = KnownSightModel.of(35.0, belief.cells == FREE)
    assert known.linked(positions[:1], positions[1:])[0]
    spec = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0, comm_model="line-of-sight")
    planner = PopulationPlanner(PlannerConfig(), spec, np.random.default_rng(seed), members=200)
    plan = planner.plan(belief, positions)
    assert isinstance(planner.comm_model, KnownSightModel)
    assert len(plan.tree_edges) == 1
    assert links_hold(plan.paths, plan.tree_edges, known), "a member whose link crosses the known wall was executed"


def test_population_with_the_disc_does_cross_the_wall_on_some_draw():
    """The check above can fail: with the disc the same draws pick a member through the wall."""
    belief = _walled_belief()
    positions = np.array([[20.0, 20.0], [20.0, 30.0]])
    known = KnownSightModel.of(35.0, belief.cells == FREE)
    spec = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
    crossed = 0
    for seed in range(6):
        planner = PopulationPlanner(PlannerConfig(), spec, np.random.default_rng(seed), members=200)
        plan = planner.plan(belief, positions)
        crossed += not links_hold(plan.paths, plan.tree_edges, known)
    assert crossed > 0


def test_fixed_base_plans_with_the_known_sight_model_under_line_of_sight():
    spec = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0, comm_model="line-of-sight")
    planner = FixedBasePlanner(PlannerConfig(), spec)
    belief = _walled_belief()
    plan = planner.plan(belief, np.array([[20.0, 20.0], [20.0, 30.0]]))
    assert isinstance(planner.pack.comm_model, KnownSightModel)
    known = KnownSightModel.of(35.0, belief.cells == FREE)
    assert links_hold(plan.paths, plan.tree_edges, known)


def test_population_end_to_end_under_line_of_sight_is_never_split():
    episode = Episode(prepare(_small("population", comm={"model": "line-of-sight"}, run={"max_iterations": 30})))
    summary = episode.run()
    assert summary.comm_model["name"] == "line-of-sight"
    assert summary.connectivity_violations == 0
