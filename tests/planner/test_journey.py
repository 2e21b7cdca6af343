"""``planner/journey.py``: a journey whose goal gets nearer than ever restarts the fallback's flat
window (soak 11's maze 2171: the window fired twice mid-journey and the fallback's convoy to the
nearest goal led the pack off its way); the progressing iterations are finitely many on a map
that does not change, so the fallback still starts whenever the loop is stuck."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any
from unittest.mock import patch

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.config import PlannerConfig
from planner.journey import PROGRESS, Journeys
from planner.placement import Placement
from planner.rewind import Rewind
from planner.spec import PackSpec

GOAL = np.array([300.0, 40.0])
STEP = 25.0
KNOWN = 5000


def _round(distances: list[float], known: int = KNOWN) -> Any:
    """A round whose robots stand at these known-path distances from ``GOAL`` on a map of ``known`` cells."""
    column = np.array(distances, dtype=np.float64).reshape(-1, 1)
    belief = SimpleNamespace(known=np.ones(known, dtype=bool))
    return SimpleNamespace(
        node_count=0, robot_count=len(distances), belief=belief, positions=np.zeros((len(distances), 2)),
        distances=SimpleNamespace(to_all=lambda points: (column, np.zeros_like(column, dtype=np.intp))),
    )  # fmt: skip


def _rewind(spare: bool) -> Rewind:
    config = PlannerConfig(spare_journeys=spare, step_radius=STEP)
    spec = PackSpec(40.0, 12.0, 1.0)
    return Rewind(config, spec, Placement(config, spec))


def _starts(spare: bool, distances: list[float]) -> int | None:
    """The call at which the fallback starts on a flat map, the goal at ``distances[k]`` at call k."""
    rewind = _rewind(spare)
    with patch.object(Rewind, "_fallback", return_value="started"):
        for call, distance in enumerate(distances):
            if rewind.plan(_round([distance + 30.0, distance]), GOAL) == "started":
                return call
    return None


def test_a_journey_a_hop_nearer_every_iteration_does_not_start_the_fallback() -> None:
    after = PlannerConfig().rewind_after
    journey = [600.0 - STEP * k for k in range(3 * after)]
    assert _starts(False, journey) == after  # the window alone: mid-journey
    assert _starts(True, journey) is None
    # once the journey stops getting nearer, the window counts to K as before
    stuck = journey[:5] + [journey[4]] * (3 * after)
    assert _starts(True, stuck) == 4 + after


def test_a_hop_and_its_retreat_set_no_record() -> None:
    after = PlannerConfig().rewind_after
    cycle = [200.0, 175.0] * (2 * after)
    assert _starts(False, cycle) == after
    assert _starts(True, cycle) == after + 1  # only the first hop gets nearer than ever


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 500.0), min_size=1, max_size=80), st.floats(1.0, 40.0))
def test_a_journey_progresses_finitely_often_on_a_map_that_does_not_change(distances: list[float], step: float) -> None:
    journeys = Journeys(step)
    progressed = sum(journeys.progressed(_round([d]), GOAL, KNOWN) for d in distances)
    assert progressed <= distances[0] / (PROGRESS * step) + 1e-9
    assert not journeys.progressed(_round([0.0]), None, KNOWN)  # no goal: no journey
