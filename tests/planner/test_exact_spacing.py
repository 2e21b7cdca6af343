"""The exact spacing test (``[planner] exact_spacing``, ``motion.clear_of_standing``): a robot's
path never comes closer than it starts to a robot that stands within the spacing of it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.config import PlannerConfig
from planner.gain import VisibilityGain
from planner.motion import admissible_motions, clear_of_standing, synchronous_samples_of
from planner.pack import PackPlanner
from planner.round import Round
from planner.spec import PackSpec, Ranges
from tests.planner.test_pack import INFLATION, SPACING, pack_positions
from tests.planner.test_paths import distance_to_cells
from tests.planner.worlds import known_belief, random_boxes
from trajopt import connected_prefix

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
EXACT = replace(PlannerConfig(), exact_spacing=True)


def _closest(path: np.ndarray, point: np.ndarray) -> float:
    """The least distance from ``point`` to the polyline ``path``, on 20 001 points per segment."""
    if len(path) == 1:
        return float(np.linalg.norm(path[0] - point))
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    return min(
        float(np.linalg.norm(a + t * (b - a) - point, axis=1).min()) for a, b in zip(path[:-1], path[1:], strict=True)
    )


def test_a_dip_between_samples_is_found() -> None:
    # Office 510^2, map seed 1876, run seed 1572 at iteration 186 (README "Liveness"): r9 stands
    # 4.88 from r11, whose move first closes in by 0.004, between two of the 64 samples.
    stander = np.array([409.252, 208.647])
    path = np.array([[409.679, 213.51], [447.052, 208.647]])
    start = float(np.linalg.norm(path[0] - stander))
    assert start < SPACING
    samples = synchronous_samples_of([path])
    assert admissible_motions(samples, None, [np.repeat(stander[None], len(samples[0]), axis=0)], np.inf, SPACING)[0]
    assert _closest(path, stander) < start - 1e-3
    assert not clear_of_standing([path], stander[None], SPACING)[0]
    # and the trajectory stage's fallback carries out none of it (its cut is exact)
    prefix = connected_prefix([path, stander[None]], np.array([[0, 1]]), transit_range=30.0, max_speed=1.0,
                              min_separation=start - 1e-6)  # fmt: skip
    assert prefix.duration < 1e-3 * np.linalg.norm(path[1] - path[0])


def test_moving_away_or_passing_far_is_clear() -> None:
    stander = np.array([[0.0, 0.0], [50.0, 50.0]])
    away = np.array([[0.0, 4.5], [0.0, 30.0]])
    past = np.array([[-20.0, 10.0], [20.0, 10.0]])  # 10 from the first at its closest: clear
    close = np.array([[-20.0, 4.0], [20.0, 4.0]])  # starts 20.4 away, passes 4 from it: not clear
    assert clear_of_standing([away, past, close, away[:1]], stander, SPACING).tolist() == [True, True, False, True]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 8), st.floats(0.0, 1.0), st.floats(4.2, SPACING - 0.01))
def test_no_plan_closes_in_on_a_robot_that_stands_within_the_spacing(seed, count, known_share, squeeze) -> None:
    """Random box worlds, a random pack plus one robot ``squeeze`` from another (as a halt or a
    cut prefix leaves them): the DFS, its draw-in and the draw-in of Algorithm 3, with the rule,
    never move a robot closer than it starts to one that stands within the spacing of it."""
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, 6, size=30)
    link = Ranges.of(EXACT, SPEC).link_range
    positions = pack_positions(rng, occupied, count, link)
    assume(positions is not None)
    assert positions is not None
    anchor = positions[rng.integers(len(positions))]
    angle = rng.uniform(0, 2 * np.pi)
    extra = anchor + squeeze * np.array([np.cos(angle), np.sin(angle)])
    others = np.linalg.norm(positions - extra, axis=1)
    assume(np.all(others >= 4.2) and 5 <= extra.min() and extra.max() <= 155)
    assume(distance_to_cells(extra[None], occupied).min() >= INFLATION + 0.5)
    positions = np.vstack([positions, extra])
    belief = known_belief(occupied, rng.random(occupied.shape) < known_share)
    planner = PackPlanner(EXACT, SPEC)
    roadmap = planner.roadmap(belief)
    gain = VisibilityGain(belief, SPEC.sensing_range)
    placement = planner.placement
    root = int(rng.integers(len(positions)))
    plans = []
    for fractions in ((1.0, 0.5, 0.25), (0.0,)):
        round_ = Round(belief, positions, roadmap, gain, roadmap.distances_from(positions))
        plans.append(placement.dfs_plan(round_, start=root, fractions=fractions)[0])
    round_ = Round(belief, positions, roadmap, gain, roadmap.distances_from(positions))
    plans.append(placement.contract(round_, root, "frontier"))
    for plan in plans:
        assert all(np.allclose(p[0], q) for p, q in zip(plan.paths, positions, strict=True))
        stands = [len(p) == 1 or np.allclose(p, p[0]) for p in plan.paths]
        for s in np.flatnonzero(stands):
            for m in np.flatnonzero(np.logical_not(stands)):
                start = float(np.linalg.norm(positions[m] - positions[s]))
                if start < SPACING:
                    assert _closest(plan.paths[m], positions[s]) >= start - 1e-6
