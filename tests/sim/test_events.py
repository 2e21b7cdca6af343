"""Scripted events (issue #16): what a fault, a stopped base or a joining robot does to a run,
and where a robot joins (``sim/joins.py``). The base station itself: ``test_base.py``."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.loop import Episode
from sim.scenario import ScenarioError, load_scenario
from sim.setup import prepare
from tests.sim.bases import NetworkProbe, small_scenario

# ---- scripted events ----


def test_a_failed_relay_splits_the_chain_and_the_survivors_rejoin():
    scenario = small_scenario(pack={"starts": [[20.0, 20.0], [50.0, 20.0], [80.0, 20.0]]},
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
    scenario = small_scenario(events=[{"kind": "comm_range", "range": 45.0, "at_iteration": 2}])
    episode = Episode(prepare(scenario, "test.toml"))
    summary = episode.run()
    assert summary.events[0]["time_to_reconnect_s"] == 0.0 and summary.disconnected_by_event_steps == 0
    assert episode.ranges.comm_range == 45.0 and episode.monitor.model.comm_range == 45.0


def test_a_stopped_base_stands_still_until_it_resumes():
    scenario = small_scenario(base={"route": [[30.0, 30.0], [110.0, 30.0]], "speed": 3.0},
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
    scenario = small_scenario(run={"max_iterations": 10},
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
    scenario = small_scenario(map={"polygons": wall}, base={"route": [[40.0, 61.5], [124.0, 61.5]], "speed": 3.0},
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
    scenario = small_scenario(map=POCKET, events=[{"kind": "robot_join", "position": [230.0, 230.0], "at": 5.0}])
    with pytest.raises(ScenarioError, match=r"\[\[events\]\]\[0\] position = \[230, 230\]: its free pocket is 54 "
                                            r"from wherever the pack or the base can go") as raised:  # fmt: skip
        prepare(scenario, "test.toml")
    assert "\n" not in str(raised.value)
    # a range event that lengthens the radio past the wall makes it reachable; so does a thinner wall
    join = {"kind": "robot_join", "position": [230.0, 230.0], "at": 5.0}
    prepare(small_scenario(map=POCKET, events=[{"kind": "comm_range", "range": 60.0, "at": 1.0}, join]), "t")
    thin = dict(POCKET, polygons=[[[180.0, 180.0], [256.0, 180.0], [256.0, 200.0], [200.0, 200.0], [200.0, 256.0],
                                   [180.0, 256.0]]])  # fmt: skip
    prepare(small_scenario(map=thin, events=[join]), "t")


def test_a_join_on_a_wreck_appears_at_the_nearest_clear_point_and_says_so(caplog):
    # r1 fails at once where it starts; a robot is then asked to join exactly there
    starts = prepare(small_scenario(), "t").starts
    scenario = small_scenario(run={"max_iterations": 3}, events=[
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
    scenario = small_scenario(run={"max_iterations": 2},
                         events=[{"kind": "robot_join", "position": [110.0, 110.0], "at_iteration": 1}])  # fmt: skip
    episode = Episode(prepare(scenario, "test.toml"))
    with caplog.at_level("INFO", logger="packexplore"):
        episode.run()
    said = [message for message in caplog.messages if "beyond R_c = 35" in message]
    assert len(said) == 1 and "the pack reconnects it" in said[0]
    assert not any("it joins at" in message for message in caplog.messages)  # not moved
