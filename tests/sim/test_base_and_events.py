"""The base station and scripted events (issue #16): validation, the schedule in physics,
the network the monitor checks, and what a fault does to a run."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sim.base import BaseClock, BaseConfig, check_route
from sim.connectivity import bottleneck_edge
from sim.loop import Episode
from sim.physics import Physics
from sim.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from sim.setup import prepare

SMALL = {"map": {"width": 128, "height": 128, "generator": "empty"}, "pack": {"count": 3},
         "run": {"max_iterations": 8, "coverage_target": 0.99}}  # fmt: skip


def _scenario(**tables: object) -> Scenario:
    data = {key: dict(value) for key, value in SMALL.items()}
    for table, values in tables.items():
        if table == "events":
            data["events"] = values  # type: ignore[assignment]
        else:
            data.setdefault(table, {}).update(values)  # type: ignore[arg-type]
    return parse_scenario(data, "test.toml")


class NetworkProbe:
    """A disturbance hook that only watches: the pack plus the base connected at every step?"""

    def __init__(self, episode: Episode) -> None:
        self.episode = episode
        self.worst = np.inf
        self.steps = 0

    def __call__(self, step: int, physics: Physics) -> None:
        # the hook runs before each step: look at the state the last step left
        episode = self.episode
        sim_time = physics.steps * physics.dt
        vertices = episode.network.vertices(physics.positions, sim_time)
        if physics.base is not None:
            np.testing.assert_allclose(np.asarray(physics.base.position), vertices[-1], atol=1e-9)
        rc = episode.network.comm_range
        self.worst = min(self.worst, rc - bottleneck_edge(vertices))
        self.steps += 1


# ---- validation ----


def test_no_base_and_no_events_leave_the_resolved_scenario_as_it_was():
    text = Scenario().to_toml()
    assert "[base]" not in text and "events" not in text
    assert parse_scenario({}).to_toml() == text


def test_base_and_events_round_trip_through_toml():
    import tomllib

    scenario = _scenario(base={"route": [[20.0, 20.0], [100.0, 20.0]], "speed": 2.0},
                         events=[{"kind": "robot_failure", "robot": 1, "at": 3.0},
                                 {"kind": "comm_range", "range": 30.0, "at_iteration": 2}])  # fmt: skip
    assert parse_scenario(tomllib.loads(scenario.to_toml()), "again.toml") == scenario


def test_a_route_through_an_obstacle_is_refused_naming_the_waypoint():
    wall = [[60.0, 10.0], [70.0, 10.0], [70.0, 40.0], [60.0, 40.0]]
    scenario = _scenario(map={"polygons": [wall]}, base={"route": [[20.0, 20.0], [100.0, 20.0]], "speed": 2.0})
    with pytest.raises(ScenarioError, match=r"\[base\] route\[1\]=\[100, 20\]: a leg from route\[0\]"):
        prepare(scenario, "test.toml")
    inside = _scenario(map={"polygons": [wall]}, base={"route": [[20.0, 20.0], [65.0, 20.0]], "speed": 2.0})
    with pytest.raises(ScenarioError, match=r"route\[1\]=\[65, 20\]: a waypoint at least radius"):
        prepare(inside, "test.toml")
    off = _scenario(base={"route": [[20.0, 20.0], [200.0, 20.0]], "speed": 2.0})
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
        prepare(_scenario(**tables), "test.toml")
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
    episode = Episode(prepare(_scenario(base={"route": [[30.0, 30.0], [100.0, 30.0], [100.0, 100.0]],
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


# ---- scripted events ----


def test_a_failed_relay_splits_the_chain_and_the_survivors_rejoin():
    scenario = _scenario(pack={"starts": [[20.0, 20.0], [50.0, 20.0], [80.0, 20.0]]},
                         run={"max_iterations": 12},
                         events=[{"kind": "robot_failure", "robot": 1, "at": 0.0}])  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    summary = episode.run()
    assert summary.connectivity_violations == 0
    assert summary.disconnected_by_event_steps > 0  # the split is counted apart
    (event,) = summary.events
    assert event["event"] == "robot_failure r1 (t=0 s)" and 0 < event["time_to_reconnect_s"] < 10
    assert summary.path_length_per_robot[1] == 0.0  # a failed robot stands still
    assert not episode.network.working[1]


def test_an_event_that_keeps_the_network_whole_reconnects_at_once():
    scenario = _scenario(events=[{"kind": "comm_range", "range": 45.0, "at_iteration": 2}])
    episode = Episode(prepare(scenario, "test.toml"))
    summary = episode.run()
    assert summary.events[0]["time_to_reconnect_s"] == 0.0 and summary.disconnected_by_event_steps == 0
    assert episode.ranges.comm_range == 45.0 and episode.monitor.model.comm_range == 45.0


def test_a_stopped_base_stands_still_until_it_resumes():
    scenario = _scenario(base={"route": [[30.0, 30.0], [110.0, 30.0]], "speed": 3.0},
                         events=[{"kind": "base_stop", "at": 1.0}, {"kind": "base_resume", "at_iteration": 5}],
                         run={"max_iterations": 6})  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    seen: list[tuple[float, float]] = []
    episode.disturbance = lambda step, physics: seen.append((physics.steps * physics.dt, physics.base.position.x))
    summary = episode.run()
    assert summary.connectivity_violations == 0
    stopped = [x for t, x in seen if 1.1 < t and not episode.network.clock.stopped]
    assert any(abs(x - 33.0) < 1e-6 for t, x in seen)  # where it stood at t = 1 s
    assert stopped and stopped[-1] > 33.0  # and drove on after the resume


def test_a_robot_joins_where_the_event_says_and_the_pack_takes_it_in():
    scenario = _scenario(run={"max_iterations": 10},
                         events=[{"kind": "robot_join", "position": [60.0, 60.0], "at_iteration": 2},
                                 {"kind": "robot_failure", "robot": 3, "at_iteration": 6}])  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    probe = NetworkProbe(episode)
    episode.disturbance = probe
    summary = episode.run()
    assert len(episode.physics.bodies) == 4 and len(summary.path_length_per_robot) == 4
    assert summary.path_length_per_robot[3] > 0  # the newcomer explored with the others
    assert summary.connectivity_violations == 0
    assert [event["time_to_reconnect_s"] is not None for event in summary.events] == [True, True]
    assert not episode.network.working[3]


@pytest.mark.slow
def test_a_base_too_fast_to_explore_with_is_followed_in_a_column_on_its_road(caplog):
    # convoy-sparse at 8 map units/s: exploring cannot keep up on the way north, between
    # obstacles; the pack strings itself behind the base on its road (it used to end the run
    # "cannot keep up" at iteration 22, t = 75 s)
    scenario = load_scenario("convoy-sparse").replace(base={"speed": 8.0}, run={"max_iterations": 30})
    with caplog.at_level("INFO", logger="packexplore.sim.loop"):
        summary = Episode(prepare(scenario)).run()
    assert summary.connectivity_violations == 0
    assert summary.termination == "max iterations", summary.termination
    assert "the pack follows the base in a column on its road" in caplog.messages


@pytest.mark.slow
def test_a_road_the_robots_cannot_pass_ends_the_run_with_the_reason_before_a_link_breaks():
    # the base (radius 1) drives through a slot 3 wide in a wall; a robot (radius 2) does not fit
    wall = [[[60.0, 0.0], [64.0, 0.0], [64.0, 60.0], [60.0, 60.0]], [[60.0, 63.0], [64.0, 63.0], [64.0, 128.0],
            [60.0, 128.0]]]  # fmt: skip
    scenario = _scenario(map={"polygons": wall}, base={"route": [[40.0, 61.5], [124.0, 61.5]], "speed": 3.0},
                         pack={"starts": [[30.0, 61.5], [30.0, 51.5], [30.0, 71.5]]},
                         run={"max_iterations": 40})  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    probe = NetworkProbe(episode)
    episode.disturbance = probe
    summary = episode.run()
    assert summary.connectivity_violations == 0 and probe.worst >= 0
    assert summary.termination.startswith("the pack cannot keep up with the base"), summary.termination
    assert "no column on its road" in summary.termination


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 50), robot=st.integers(0, 3), when=st.floats(0.0, 10.0), drop=st.floats(28.0, 35.0))
def test_on_random_worlds_a_fault_is_never_a_violation_and_the_rest_stays_connected(seed, robot, when, drop):
    scenario = load_scenario("paper-sparse").replace(
        map={"width": 160, "height": 160, "generator": "sparse", "seed": seed}, pack={"count": 4},
        run={"max_iterations": 12},
        events=[{"kind": "robot_failure", "robot": robot, "at": when},
                {"kind": "comm_range", "range": drop, "at_iteration": 6}],
    )  # fmt: skip
    episode = Episode(prepare(scenario, "random.toml"))
    summary = episode.run()
    assert summary.connectivity_violations == 0, summary
    assert len(summary.events) == 2 and not episode.network.working[robot]
    if when == 0.0:
        assert summary.path_length_per_robot[robot] == 0.0  # a robot failed at t = 0 never moved
    # every window the faults opened closed again, or the run ended inside it
    assert all(event["time_to_reconnect_s"] is not None for event in summary.events) or episode.network.split


# ---- where a robot joins (sim/joins.py) ----

POCKET = {"width": 256, "height": 256, "generator": "empty",
          "polygons": [[[150.0, 150.0], [256.0, 150.0], [256.0, 200.0], [200.0, 200.0], [200.0, 256.0],
                        [150.0, 256.0]]]}  # fmt: skip
"""An L-shaped wall 50 thick closing off the map's top right corner: a pocket no robot can drive into."""


def test_a_join_the_radio_can_never_reach_is_refused_in_one_line():
    scenario = _scenario(map=POCKET, events=[{"kind": "robot_join", "position": [230.0, 230.0], "at": 5.0}])
    with pytest.raises(ScenarioError, match=r"\[\[events\]\]\[0\] position = \[230, 230\]: its free pocket is 54 "
                                            r"from wherever the pack or the base can go") as raised:  # fmt: skip
        prepare(scenario, "test.toml")
    assert "\n" not in str(raised.value)
    # a range event that lengthens the radio past the wall makes it reachable; so does a thinner wall
    join = {"kind": "robot_join", "position": [230.0, 230.0], "at": 5.0}
    prepare(_scenario(map=POCKET, events=[{"kind": "comm_range", "range": 60.0, "at": 1.0}, join]), "t")
    thin = dict(POCKET, polygons=[[[180.0, 180.0], [256.0, 180.0], [256.0, 200.0], [200.0, 200.0], [200.0, 256.0],
                                   [180.0, 256.0]]])  # fmt: skip
    prepare(_scenario(map=thin, events=[join]), "t")


def test_a_join_on_a_wreck_appears_at_the_nearest_clear_point_and_says_so(caplog):
    # r1 fails at once where it starts; a robot is then asked to join exactly there
    starts = prepare(_scenario(), "t").starts
    scenario = _scenario(run={"max_iterations": 3}, events=[
        {"kind": "robot_failure", "robot": 1, "at": 0.0},
        {"kind": "robot_join", "position": [float(starts[1][0]), float(starts[1][1])], "at_iteration": 1}])  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    with caplog.at_level("INFO", logger="packexplore"):
        summary = episode.run()
    said = [message for message in caplog.messages if "robot_join" in message and "it joins at" in message]
    assert len(said) == 1 and "r1 stands 0 from it" in said[0]
    x, y = (float(v) for v in said[0].rsplit("(", 1)[1].rstrip(")").split(", "))
    gap = np.linalg.norm(np.array([x, y]) - starts[1])
    spacing = episode.ranges.min_separation
    assert spacing <= gap <= spacing + scenario.pack.radius  # the nearest ring that is clear
    assert len(episode.physics.bodies) == 4 and summary.connectivity_violations == 0


def test_join_spot_keeps_a_clear_position_and_moves_a_blocked_one_to_the_nearest_clear_point():
    from sim.joins import join_spot

    robots = np.array([[50.0, 50.0], [56.0, 50.0]])
    args = dict(obstacles=shapely.box(0.0, 60.0, 100.0, 100.0), width=100.0, height=100.0, radius=2.0,
                inflation=3.0, min_separation=5.0, search=35.0)  # fmt: skip
    spot, why = join_spot((20.0, 20.0), robots, **args)
    assert why is None and np.array_equal(spot, [20.0, 20.0])
    spot, why = join_spot((53.0, 50.0), robots, **args)  # between the two robots
    assert why is not None and "stands 3 from it" in why
    assert np.linalg.norm(robots - spot, axis=1).min() >= 5.0 and np.linalg.norm(spot - [53.0, 50.0]) <= 5.0
    assert shapely.distance(args["obstacles"], shapely.Point(*spot)) >= 3.0
    crowd = np.array([[x, y] for x in np.arange(0.0, 101.0, 4.0) for y in np.arange(0.0, 61.0, 4.0)])
    with pytest.raises(ValueError, match="no clear point within 35"):
        join_spot((50.0, 30.0), crowd, **args)


def test_a_join_out_of_range_joins_where_asked_and_says_how_far_it_is(caplog):
    scenario = _scenario(run={"max_iterations": 2},
                         events=[{"kind": "robot_join", "position": [110.0, 110.0], "at_iteration": 1}])  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    with caplog.at_level("INFO", logger="packexplore"):
        episode.run()
    said = [message for message in caplog.messages if "beyond R_c = 35" in message]
    assert len(said) == 1 and "the pack reconnects it" in said[0]
    assert not any("it joins at" in message for message in caplog.messages)  # not moved
