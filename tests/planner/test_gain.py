"""Visibility and metric gain on hand-built belief maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.belief import FREE, OCCUPIED, BeliefMap
from planner.gain import MIN_TRAVEL, VisibilityGain, metric_gain

SENSING_RANGE = 20.0


def test_all_unknown_disc_gives_one() -> None:
    belief = BeliefMap.empty(100, 100)
    gain = VisibilityGain(belief, SENSING_RANGE)(np.array([[50.5, 50.5], [40.2, 61.7]]))
    assert gain == pytest.approx([1.0, 1.0], abs=0.02)


def test_fully_known_disc_gives_zero() -> None:
    belief = BeliefMap.empty(100, 100)
    belief.cells[20:81, 20:81] = FREE
    assert VisibilityGain(belief, SENSING_RANGE)(np.array([[50.0, 50.0]]))[0] == 0.0


def test_known_half_disc_gives_half() -> None:
    belief = BeliefMap.empty(100, 100)
    belief.cells[:, :50] = FREE
    assert VisibilityGain(belief, SENSING_RANGE)(np.array([[50.0, 50.5]]))[0] == pytest.approx(0.5, abs=0.03)


def test_wall_hides_what_is_behind_it() -> None:
    belief = BeliefMap.empty(100, 100)
    belief.cells[:, 55] = OCCUPIED  # a wall 5 cells to the right, the whole map tall
    gain = VisibilityGain(belief, SENSING_RANGE)
    hidden = gain(np.array([[50.5, 50.5]]))[0]
    # Everything right of the wall is hidden: the visible part is the disc left of x = 55.
    theta = math.acos(4.5 / SENSING_RANGE)
    segment = SENSING_RANGE**2 * (theta - math.sin(theta) * math.cos(theta))
    expected = 1 - segment / (math.pi * SENSING_RANGE**2) - (2 * SENSING_RANGE * math.sin(theta)) / (
        math.pi * SENSING_RANGE**2
    )
    assert hidden == pytest.approx(expected, abs=0.04)
    assert hidden < gain(np.array([[30.5, 50.5]]))[0]


def test_map_edge_and_outside_points() -> None:
    belief = BeliefMap.empty(100, 100)
    gain = VisibilityGain(belief, SENSING_RANGE)(np.array([[0.5, 50.5], [-3.0, 50.0], [50.0, 100.0]]))
    assert gain[0] == pytest.approx(0.5, abs=0.04)  # half the disc lies off the map
    assert gain[1] == 0.0 and gain[2] == 0.0


def test_metric_gain_handles_zero_and_unreachable() -> None:
    visibility = np.array([0.5, 0.5, 0.5, 0.0])
    distance = np.array([0.0, 10.0, np.inf, 5.0])
    metric = metric_gain(visibility, distance)
    assert metric[0] == pytest.approx(0.5 / MIN_TRAVEL)
    assert metric[1] == pytest.approx(0.05)
    assert metric[2] == 0.0 and metric[3] == 0.0
    assert np.all(np.isfinite(metric))
