"""External nodes' schedules (core/nodes.py): where a given node is at any time."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.nodes import ExternalNode, Fixed, Waypoints, node_positions

coordinates = st.floats(0.0, 500.0)
routes = st.lists(st.tuples(coordinates, coordinates), min_size=1, max_size=6)


@given(route=routes, speed=st.floats(0.0, 10.0), time=st.floats(0.0, 1e4), loop=st.booleans())
def test_a_node_on_waypoints_stays_on_its_route_and_never_outruns_its_speed(route, speed, time, loop) -> None:
    schedule = Waypoints(route, speed, start_time=1.0, loop=loop)
    here, later = schedule.position_at(time), schedule.position_at(time + 0.5)
    points = np.array(route + (route[:1] if loop else []))
    # on some leg of the route (within float slack)
    gaps = []
    for start, end in zip(points[:-1], points[1:], strict=True) if len(points) > 1 else [(points[0], points[0])]:
        leg = end - start
        share = 0.0 if not leg.any() else float(np.clip(np.dot(here - start, leg) / np.dot(leg, leg), 0.0, 1.0))
        gaps.append(float(np.linalg.norm(here - (start + share * leg))))
    assert min(gaps) <= 1e-6 * (1 + np.abs(points).max())
    assert np.linalg.norm(later - here) <= 0.5 * speed + 1e-6


def test_a_node_waits_for_its_start_time_then_drives_and_waits_at_the_end() -> None:
    schedule = Waypoints([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)], speed=2.0, start_time=5.0)
    assert not schedule.fixed
    np.testing.assert_allclose(schedule.position_at(0.0), [0.0, 0.0])
    np.testing.assert_allclose(schedule.position_at(5.0), [0.0, 0.0])
    np.testing.assert_allclose(schedule.position_at(10.0), [10.0, 0.0])
    np.testing.assert_allclose(schedule.position_at(12.5), [10.0, 5.0])
    np.testing.assert_allclose(schedule.position_at(1e6), [10.0, 10.0])


def test_a_looping_node_comes_round_again() -> None:
    schedule = Waypoints([(0.0, 0.0), (10.0, 0.0)], speed=1.0, loop=True)
    np.testing.assert_allclose(schedule.position_at(15.0), [5.0, 0.0])  # on the way back
    np.testing.assert_allclose(schedule.position_at(23.0), [3.0, 0.0])  # round again


def test_speed_zero_or_one_waypoint_is_a_fixed_node() -> None:
    assert Waypoints([(3.0, 4.0), (9.0, 9.0)], speed=0.0).fixed
    assert Waypoints([(3.0, 4.0)], speed=5.0, loop=True).fixed
    assert Fixed((3.0, 4.0)).fixed
    node = ExternalNode("base", Waypoints([(3.0, 4.0), (9.0, 9.0)], speed=0.0), time=100.0)
    np.testing.assert_array_equal(node.position, [3.0, 4.0])
    np.testing.assert_array_equal(node.position_after(50.0), [3.0, 4.0])


def test_a_node_is_asked_where_it_is_now_and_later() -> None:
    node = ExternalNode("truck", Waypoints([(0.0, 0.0), (100.0, 0.0)], speed=4.0), time=10.0)
    np.testing.assert_allclose(node.position, [40.0, 0.0])
    np.testing.assert_allclose(node.position_after(5.0), [60.0, 0.0])
    assert node_positions([node, ExternalNode("base", Fixed((1.0, 2.0)))]).shape == (2, 2)
    assert node_positions([]).shape == (0, 2)


@pytest.mark.parametrize(
    ("route", "speed", "message"),
    [([], 1.0, "route="), ([(0.0, float("nan"))], 1.0, "route="), ([(0.0, 0.0)], -1.0, "speed="),
     ([(0.0, 0.0)], float("inf"), "speed=")],
)  # fmt: skip
def test_a_bad_schedule_is_refused_with_its_value(route, speed, message) -> None:
    with pytest.raises(ValueError, match=message):
        Waypoints(route, speed)
