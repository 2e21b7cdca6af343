"""The lazy best-first placement of a robot's fallback candidates (issue 14) against the full
evaluation it replaced: the same choice, or the same refusal, on random worlds."""

from __future__ import annotations

import copy

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.config import PackSpec, PlannerConfig
from planner.gain import VisibilityGain, metric_gain
from planner.pack import PackPlanner
from planner.placement import Placement
from planner.round import Round, best, circle
from tests.planner.worlds import known_belief, random_boxes

SPEC = PackSpec(comm_range=35.0, sensing_range=20.0, robot_radius=2.0)
CONFIG = PlannerConfig()


def reference_place_among(placement: Placement, round_: Round, robot: int, candidates: np.ndarray) -> bool:
    """``Placement._place_among(..., anchor=None, record=False)`` as it was: every candidate's path
    and trackability, then the best."""
    visibility = round_.gain(candidates)
    distance, via = round_.distances.to(robot, candidates)
    metric = metric_gain(visibility, distance)
    admissible = round_.roadmap.is_clear(candidates) & np.isfinite(distance) & placement._spaced(round_, candidates)
    reachable = np.flatnonzero(admissible)
    paths = {int(i): round_.distances.path(robot, candidates[i], via[i]) for i in reachable}
    admissible[reachable] = placement._trackable_all(round_, robot, list(paths.values()))
    if not admissible.any():
        return False
    chosen = best(metric, distance, admissible)
    round_.assign(robot, candidates[chosen], paths[chosen])
    return True


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.integers(0, 8), st.integers(3, 7))
def test_lazy_fallback_placement_equals_the_full_one(seed: int, boxes: int, robots: int) -> None:
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, 160, 160, boxes, size=40)
    known = rng.random(occupied.shape) < 0.6
    belief = known_belief(occupied, known)
    placement = Placement(CONFIG, SPEC)
    roadmap = PackPlanner(CONFIG, SPEC).roadmap(belief)
    # a loose pack, some robots perhaps in obstacles' inflation
    positions = rng.uniform(50, 110, size=(robots, 2))
    round_ = Round(belief, positions, roadmap, VisibilityGain(belief, SPEC.sensing_range),
                   roadmap.distances_from(positions))  # fmt: skip
    # the robots before the last are placed: each moves somewhere near, some far (long, stretched motions)
    for k in range(robots - 1):
        target = positions[k] + rng.normal(0, rng.choice([3.0, 15.0, 40.0]), size=2)
        round_.parent[k] = k - 1 if k else -1
        round_.assign(k, target, np.stack([positions[k], target]))
    del round_.parent[0]
    robot, parent = robots - 1, int(rng.integers(0, robots - 1))
    round_.parent[robot] = parent
    centre = round_.targets[parent]
    link = placement.link_range
    # the fallback rings and samples along the parent's path, as ``_place`` tries them
    candidates = np.concatenate([
        circle(centre, link * 2 / 3, CONFIG.angles), circle(centre, link / 3, CONFIG.angles),
        rng.uniform(centre - link, centre + link, size=(int(rng.integers(0, 60)), 2)),
    ])  # fmt: skip
    reference = copy.deepcopy(round_)
    assert placement._place_among(round_, robot, candidates, None, record=False) == reference_place_among(
        placement, reference, robot, candidates
    )
    assert round_.targets.tobytes() == reference.targets.tobytes()
    assert round_.paths[robot].tobytes() == reference.paths[robot].tobytes()
    assert round_.assigned.tobytes() == reference.assigned.tobytes()
