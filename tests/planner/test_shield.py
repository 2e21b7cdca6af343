"""The connectivity shield: whatever is requested, the plan keeps every promise of a pack plan."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.motion import motion_admissible, synchronous_samples
from planner.shield import Shield
from planner.spec import PackSpec, Ranges
from tests.planner.test_pack import CONFIG, SPEC, check_plan, pack_positions
from tests.planner.worlds import known_belief, random_boxes

RANGES = Ranges.of(CONFIG, SPEC)


def check_trackable(plan, positions) -> None:
    """The synchronous schedule of every tree link keeps it within the transit range."""
    for parent, child in plan.tree_edges:
        start = np.linalg.norm(positions[parent] - positions[child])
        assert motion_admissible(synchronous_samples(plan.paths[child]), synchronous_samples(plan.paths[parent]), [],
                                 max(RANGES.transit_range, start), 0.0)  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(1, 6), st.floats(0.0, 1.0), st.sampled_from(["uniform", "one", "same"]))
def test_any_request_becomes_a_connected_executable_plan(seed, count, known_share, kind) -> None:
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    positions = pack_positions(rng, occupied, count, RANGES.link_range)
    assume(positions is not None)
    belief = known_belief(occupied, rng.random(occupied.shape) < known_share)
    if kind == "uniform":  # anywhere on the map, obstacles included
        requested = rng.uniform(-10, 170, (count, 2))
    elif kind == "one":  # one robot leaves, the others stay
        requested = positions.copy()
        requested[rng.integers(count)] = rng.uniform(0, 160, 2)
    else:  # everyone to the same point
        requested = np.repeat(rng.uniform(0, 160, (1, 2)), count, axis=0)
    shielded = Shield(CONFIG, SPEC).project(belief, positions, requested)
    check_plan(shielded.plan, positions, belief)
    check_trackable(shielded.plan, positions)
    assert np.allclose(shielded.shift, np.linalg.norm(shielded.plan.targets - requested, axis=1))


def test_an_admissible_request_passes_unchanged() -> None:
    belief = BeliefMap.empty(160, 160)
    belief.cells[:] = 1  # all known free
    positions = np.array([[40.0, 40.0], [60.0, 40.0], [40.0, 60.0]])
    shield = Shield(CONFIG, SPEC)
    for requested in (positions, positions + (15.0, 10.0)):
        shielded = shield.project(belief, positions, requested)
        assert not shielded.held
        np.testing.assert_allclose(shielded.plan.targets, requested)
        assert shielded.shift.max() < 1e-9


def test_a_robot_sent_away_is_pulled_back_to_its_link_range() -> None:
    belief = BeliefMap.empty(160, 160)
    belief.cells[:] = 1
    positions = np.array([[40.0, 40.0], [60.0, 40.0]])
    requested = np.array([[40.0, 40.0], [150.0, 40.0]])
    shielded = Shield(CONFIG, SPEC).project(belief, positions, requested)
    targets = shielded.plan.targets
    # robot 1 goes as far right as its link allows while robot 0 stays, or robot 1 goes all the
    # way and robot 0 follows to within the link range: either changes the request by 110 - L
    assert np.linalg.norm(targets[1] - targets[0]) <= RANGES.link_range + 1e-9
    assert shielded.shift.sum() == pytest.approx(110.0 - RANGES.link_range)
    assert not shielded.held


def test_a_non_finite_request_means_stay_and_a_hold_keeps_every_link() -> None:
    spec = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
    shield = Shield(PlannerConfig(), spec)
    positions = np.array([[20.0, 20.0], [26.0, 20.0], [26.0, 48.0]])
    requested = np.array([[np.nan, np.nan], [26.0, 20.0], [np.inf, 3.0]])
    shielded = shield.project(BeliefMap.empty(60, 60), positions, requested)
    np.testing.assert_allclose(shielded.plan.targets, positions)
    assert shielded.shift.max() == 0.0
    hold = shield.hold(np.array([[20.0, 20.0], [26.0, 20.0], [26.0, 53.0]]))  # the last resort
    assert len(hold.tree_edges) == 2 and hold.link_range == pytest.approx(33.0)  # links as long as they are
