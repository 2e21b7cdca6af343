"""The base station (issue #16): validation of bases and events, and the schedule in physics
with the network the monitor checks. What a scripted event does to a run: ``test_events.py``."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sim.base import BaseClock, BaseConfig, check_route
from sim.loop import Episode
from sim.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from sim.setup import prepare
from tests.sim.bases import NetworkProbe, small_scenario

# ---- validation ----


def test_no_base_and_no_events_leave_the_resolved_scenario_as_it_was():
    text = Scenario().to_toml()
    assert "[base]" not in text and "events" not in text
    assert parse_scenario({}).to_toml() == text


def test_base_and_events_round_trip_through_toml():
    import tomllib

    scenario = small_scenario(base={"route": [[20.0, 20.0], [100.0, 20.0]], "speed": 2.0},
                         events=[{"kind": "robot_failure", "robot": 1, "at": 3.0},
                                 {"kind": "comm_range", "range": 30.0, "at_iteration": 2}])  # fmt: skip
    assert parse_scenario(tomllib.loads(scenario.to_toml()), "again.toml") == scenario


def test_a_route_through_an_obstacle_is_refused_naming_the_waypoint():
    wall = [[60.0, 10.0], [70.0, 10.0], [70.0, 40.0], [60.0, 40.0]]
    scenario = small_scenario(map={"polygons": [wall]}, base={"route": [[20.0, 20.0], [100.0, 20.0]], "speed": 2.0})
    with pytest.raises(ScenarioError, match=r"\[base\] route\[1\]=\[100, 20\]: a leg from route\[0\]"):
        prepare(scenario, "test.toml")
    inside = small_scenario(map={"polygons": [wall]}, base={"route": [[20.0, 20.0], [65.0, 20.0]], "speed": 2.0})
    with pytest.raises(ScenarioError, match=r"route\[1\]=\[65, 20\]: a waypoint at least radius"):
        prepare(inside, "test.toml")
    off = small_scenario(base={"route": [[20.0, 20.0], [200.0, 20.0]], "speed": 2.0})
    with pytest.raises(ScenarioError, match=r"route\[1\]=\[200, 20\]: a waypoint inside the 128x128 map"):
        prepare(off, "test.toml")


def test_a_loop_checks_its_closing_leg():
    wall = shapely.box(40.0, 40.0, 60.0, 60.0)
    config = BaseConfig(route=((20.0, 20.0), (100.0, 20.0), (100.0, 100.0)), speed=1.0, loop=True)
    with pytest.raises(ValueError, match=r"route\[0\]=\[20, 20\]: a leg from route\[2\]"):
        check_route(config, 128, 128, wall)
    check_route(BaseConfig(route=config.route, speed=1.0), 128, 128, wall)  # no closing leg: fine


@pytest.mark.parametrize(
    ("tables", "message"),
    [
        ({"base": {"route": [[20.0, 20.0]], "speed": 9.5}}, r"\[base\] speed = 9.5: expected below 0.9"),
        ({"base": {"route": [[20.0, 20.0], [90.0, 20.0]], "speed": 2.0}, "run": {"planner": "population"}},
         r"planner = 'population' with a moving \[base\]"),
        ({"base": {"route": [[120.0, 120.0]]}}, r"the starting pack is .* from the base"),
        ({"events": [{"kind": "robot_failure", "robot": 3, "at": 1.0}]}, r"\[\[events\]\]\[0\] robot = 3"),
        ({"events": [{"kind": "base_stop", "at": 1.0}]}, r"kind = 'base_stop': needs a \[base\]"),
        ({"events": [{"kind": "comm_range", "range": 30.0, "at": 1.0, "at_iteration": 2}]},
         r"at=1.0, at_iteration=2: expected exactly"),
        ({"events": [{"kind": "comm_range", "at": 1.0}]}, r"range: missing; kind = 'comm_range' needs it"),
        ({"events": [{"kind": "comm_range", "range": 30.0, "robot": 1, "at": 1.0}]}, r"robot=1: not a key of kind"),
        ({"events": [{"kind": "robot_crash", "robot": 1, "at": 1.0}]}, r"kind='robot_crash': one of robot_failure"),
        ({"events": [{"kind": "base_stop", "at": 1.0, "when": 2}]}, r"unknown key 'when'"),
        # a table without its kind: one line, not a TypeError
        ({"events": [{"at": 1.0, "robot": 0}]}, r"\[\[events\]\]\[0\]: missing key 'kind'; .* one of robot_failure"),
        ({"events": [{}]}, r"missing key 'kind'"),
        # every robot failing would leave no pack to plan for (the planner's start robot of nothing)
        ({"events": [{"kind": "robot_failure", "robot": k, "at": 0.0} for k in range(3)]},
         r"\[\[events\]\]\[2\] robot = 2: every robot would have failed"),
        ({"events": [{"kind": "robot_failure", "robot": 1, "at": 0.0}, {"kind": "robot_failure", "robot": 1,
                                                                         "at_iteration": 2}]},
         r"\[\[events\]\]\[1\] robot = 1: \[\[events\]\]\[0\] already fails it"),
        # a comm_range event is held to the physical minimum of R_c as [comm] range is (check = run)
        ({"events": [{"kind": "comm_range", "range": 0.5, "at": 1.0}]},
         r"\[\[events\]\]\[0\] range = 0.5 with \[run\] deviation_limit = 0.35: a halt could break a link"),
        # a moving base widens the halt slack: refused by check, not by a ValueError once the run starts
        ({"pack": {"count": 2, "spacing": 6.0}, "comm": {"range": 8.5},
          "base": {"route": [[40.0, 40.0], [70.0, 40.0]], "speed": 8.0}},
         r"\[comm\] range = 8.5 .* a halt could break a link; .* = 8.9"),
        # a robot that joins at the start on top of a starting robot
        ({"events": [{"kind": "robot_join", "position": [38.0, 37.0], "at_iteration": 0}]},
         r"\[\[events\]\]\[0\] position = \[38, 37\]: a robot starts 1.37 from it"),
        # a [base] with settings but no route is not silently no base
        ({"base": {"speed": 2.0}}, r"\[base\] route=\[\]: expected at least one \[x, y\] waypoint .*speed = 2.0"),
        ({"base": {"route": [], "loop": True}}, r"\[base\] route=\[\]: .*loop = True"),
    ],
)
def test_bad_bases_and_events_get_one_line_naming_the_key(tables, message):
    with pytest.raises(ScenarioError, match=message) as raised:
        prepare(small_scenario(**tables), "test.toml")
    assert "\n" not in str(raised.value)


# ---- the schedule ----


def test_the_base_clock_stops_and_resumes_where_it_stopped():
    clock = BaseClock(BaseConfig(route=((0.0, 0.0), (100.0, 0.0)), speed=2.0, start_time=1.0))
    assert clock.position(3.0).tolist() == [4.0, 0.0]
    clock.stop(3.0)
    assert clock.position(10.0).tolist() == [4.0, 0.0] and clock.node(10.0).fixed
    clock.resume(10.0)
    assert clock.position(12.0).tolist() == [8.0, 0.0]
    node = clock.node(12.0)
    assert node.position.tolist() == [8.0, 0.0] and node.position_after(1.0).tolist() == [10.0, 0.0]


def test_the_road_ahead_is_the_route_the_base_drives_corners_laps_and_end_included():
    from sim.network import Network

    def road(config: BaseConfig, at: float, duration: float, stop: float | None = None):
        network = Network(config, 35.0, np.ones(1, dtype=bool))
        if stop is not None:
            network.clock.stop(stop)
        return network.base_road(at, duration)

    corner = BaseConfig(route=((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)), speed=2.0)
    points, seconds = road(corner, 3.0, 4.0)
    np.testing.assert_allclose(points, [[6.0, 0.0], [10.0, 0.0], [10.0, 4.0]])
    assert seconds == pytest.approx(4.0)
    points, seconds = road(corner, 8.0, 10.0)  # cut where the route ends
    np.testing.assert_allclose(points, [[10.0, 6.0], [10.0, 10.0]])
    assert seconds == pytest.approx(2.0)
    assert road(corner, 11.0, 1.0) is None and road(corner, 3.0, 1.0, stop=2.0) is None
    lap = BaseConfig(route=((0.0, 0.0), (10.0, 0.0)), speed=2.0, loop=True)
    points, seconds = road(lap, 9.0, 2.0)  # across the end of a lap
    np.testing.assert_allclose(points, [[2.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    late = BaseConfig(route=((0.0, 0.0), (10.0, 0.0)), speed=2.0, start_time=5.0)
    assert road(late, 1.0, 2.0) is None  # not driving yet


def test_the_kinematic_base_follows_its_route_and_the_pack_keeps_it():
    episode = Episode(prepare(small_scenario(base={"route": [[30.0, 30.0], [100.0, 30.0], [100.0, 100.0]],
                                                "speed": 3.0}), "test.toml"))  # fmt: skip
    probe = NetworkProbe(episode)
    episode.disturbance = probe
    summary = episode.run()
    assert probe.steps > 100 and probe.worst >= 0
    assert summary.connectivity_violations == 0
    assert summary.disconnected_by_event_steps is None  # no [[events]]: the summary has no event fields
    sim_time = episode.physics.steps * episode.physics.dt
    assert episode.physics.base is not None
    np.testing.assert_allclose(np.asarray(episode.physics.base.position), episode.network.base_at(sim_time))
    assert np.linalg.norm(episode.network.base_at(sim_time) - [30.0, 30.0]) > 20  # it drove on


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 50), speed=st.floats(0.5, 6.0), heading=st.floats(0.0, 2 * np.pi))
def test_on_random_worlds_the_pack_and_a_moving_base_stay_connected_at_every_step(seed, speed, heading):
    scenario = load_scenario("paper-sparse").replace(
        map={"width": 160, "height": 160, "generator": "sparse", "seed": seed}, pack={"count": 3},
        run={"max_iterations": 10},
    )  # fmt: skip
    setup = prepare(scenario, "random.toml")
    start = setup.starts.mean(axis=0)
    end = np.clip(start + 90.0 * np.array([np.cos(heading), np.sin(heading)]), 5.0, 155.0)
    config = BaseConfig(route=(tuple(start), tuple(end)), speed=speed)
    try:
        check_route(config, 160, 160, setup.world.obstacle_union)
    except ValueError:
        assume(False)
    scenario = scenario.replace(base={"route": [list(start), list(end)], "speed": speed})
    episode = Episode(prepare(scenario, "random.toml"))
    probe = NetworkProbe(episode)
    episode.disturbance = probe
    summary = episode.run()
    assert summary.connectivity_violations == 0, summary
    assert probe.worst >= 0
    assert summary.termination in ("max iterations", "coverage target reached") or "base" in summary.termination


@pytest.mark.slow
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 50), speed=st.floats(6.0, 8.9), turn=st.floats(-2.0, 2.0))
def test_on_random_worlds_a_base_too_fast_to_explore_with_never_costs_a_link(seed, speed, turn):
    # a road with a corner, driven near the speed limit: the pack escorts it, follows it in a
    # column, or ends the run saying why, but never breaks a link
    scenario = load_scenario("paper-sparse").replace(
        map={"width": 160, "height": 160, "generator": "sparse", "seed": seed}, pack={"count": 3},
        run={"max_iterations": 10},
    )  # fmt: skip
    setup = prepare(scenario, "random.toml")
    start = setup.starts.mean(axis=0)
    heading = float(np.arctan2(80.0 - start[1], 80.0 - start[0]))  # toward the middle, then turn
    corner = np.clip(start + 60.0 * np.array([np.cos(heading), np.sin(heading)]), 5.0, 155.0)
    end = np.clip(corner + 60.0 * np.array([np.cos(heading + turn), np.sin(heading + turn)]), 5.0, 155.0)
    route = [list(start), list(corner), list(end)]
    try:
        check_route(BaseConfig(route=tuple(map(tuple, route)), speed=speed), 160, 160, setup.world.obstacle_union)
    except ValueError:
        assume(False)
    episode = Episode(prepare(scenario.replace(base={"route": route, "speed": speed}), "random.toml"))
    probe = NetworkProbe(episode)
    episode.disturbance = probe
    summary = episode.run()
    assert summary.connectivity_violations == 0, summary
    assert probe.worst >= 0
    assert summary.termination in ("max iterations", "coverage target reached") or "base" in summary.termination


def test_the_fixed_base_baseline_is_a_base_of_speed_zero():
    scenario = load_scenario("paper-sparse").replace(
        map={"width": 160, "height": 160, "generator": "sparse", "seed": 2}, pack={"count": 3},
        run={"max_iterations": 15, "planner": "fixed-base"},
    )  # fmt: skip
    baseline = Episode(prepare(scenario)).run().deterministic()
    centroid = prepare(scenario).starts.mean(axis=0)
    explicit = scenario.replace(run={"planner": "pack"}, base={"route": [centroid.tolist()], "speed": 0.0})
    based = Episode(prepare(explicit)).run().deterministic()
    assert {**based, "planner": "fixed-base"} == baseline
