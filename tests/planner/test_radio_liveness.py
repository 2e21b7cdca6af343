"""Safety and liveness of the pack planner under the wall-aware comm models (issue 15).

The teleport loop of ``test_liveness.py`` on random box worlds, with the planner told a
wall-aware ``comm_model`` (all of them plan alike: on the belief's known-clear cells,
``core.comm.KnownSightModel``). The guarantees of ``planner/sight.py``: every refined
instant of every executed synchronous move keeps the pack connected under that model
against the *true* boxes (the planner never saw them whole), and every run ends before
the iteration limit, at its target, with "no reachable frontier" or with "every reachable
frontier failed". That such an end leaves no cell unknown that a robot's footprint could
reach is tested on the draws hypothesis found stalling (``test_the_known_stalls_end``)
and on a draw whose roadmap closed a gap the footprint passes (``test_a_known_early_end``;
since the tenth session "no reachable frontier" is verified on a bevelled roadmap,
``planner/honest.py``), but not on every draw: it is not guaranteed. (Planned with the
disc instead, 7 of 12 such runs split the pack under line of sight: the safety test can fail.)
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from core.comm import COMM_MODELS, DiscModel, make_comm_model
from core.polyline import path_length, point_along
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.interface import FRONTIER_FAILED, NO_REACHABLE_FRONTIER
from planner.motion import refined, synchronous_samples
from planner.pack import PackPlanner
from planner.spec import PackSpec
from sim.monitor import ConnectivityMonitor
from tests.planner.test_liveness import COMM, FOOTPRINT_SLACK, RADIUS, SENSING, SIZE, TARGET, _clearance, _starts
from tests.planner.worlds import grid_scan, random_boxes

MAX_ITERATIONS = 200

TARGET_REACHED = "coverage target reached"

LIDAR_SLACK = FOOTPRINT_SLACK + 1.0
"""``test_liveness.FOOTPRINT_SLACK`` plus one cell: the grid lidar ends a ray 0.125 short of
its hit, so the cell in front of a seen face can be marked OCCUPIED and every face may be
one cell fatter on the belief than in the truth [cells]. (With the disc's slack alone a
gap exactly 11 cells wide counted as reachable, 626968, and the disc's pack too ended
with 1145 cells of it unknown.)"""

WALL_AWARE = sorted(name for name in COMM_MODELS if name != DiscModel.name)


def _stop_fraction(clearance: np.ndarray, paths: list[np.ndarray]) -> float:
    """Where the synchronous move stops before a robot would touch a true obstacle (``_jump``'s rule)."""
    lengths = np.array([path_length(path) for path in paths])
    fractions = np.linspace(0.0, 1.0, int(np.ceil(lengths.max(initial=0.0) / 0.5)) + 2)
    stop = 1.0
    for path, length in zip(paths, lengths, strict=True):
        samples = np.array([point_along(path, f * length)[0] for f in fractions])
        cols, rows = np.clip(samples.astype(int), 0, SIZE - 1).T
        room = clearance[rows, cols]
        blocked = np.flatnonzero(room < min(RADIUS + 0.75, room[0]) - 1e-9)
        if len(blocked):
            stop = min(stop, fractions[max(blocked[0] - 1, 0)])
    return stop


def _episode(seed: int, count: int, boxes: int, model: str = "line-of-sight"):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=36)
    clearance = _clearance(occupied)
    starts = _starts(clearance, count, rng)
    if starts is None:
        return None
    rows, cols = np.nonzero(occupied)
    truth = shapely.union_all(shapely.box(cols, rows, cols + 1.0, rows + 1.0))
    monitor = ConnectivityMonitor(make_comm_model(model, COMM, truth))
    if monitor.observe(starts) < 0:
        return None  # the start formation itself is split by a wall
    config = PlannerConfig()
    planner = PackPlanner(config, PackSpec(COMM, SENSING, RADIUS, model))
    labels, _ = ndimage.label(~occupied)
    start_cols, start_rows = starts.astype(int).T
    reachable = labels == labels[start_rows[0], start_cols[0]]
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = starts.copy()
    termination = None
    for _iteration in range(MAX_ITERATIONS):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        if np.count_nonzero(belief.known & reachable) >= TARGET * np.count_nonzero(reachable):
            termination = TARGET_REACHED
            break
        plan = planner.plan(belief, positions)
        if plan.termination is not None:
            termination = plan.termination
            break
        stop = _stop_fraction(clearance, plan.paths)
        cut = [point_along(path, stop * path_length(path))[1] for path in plan.paths]
        moving = np.stack(refined(*(synchronous_samples(path) for path in cut)), axis=1)  # (S, N, 2)
        for instant in moving:
            monitor.observe(instant)
        positions = moving[-1].copy()
    inflation = RADIUS + config.clearance + config.simplify_tolerance + LIDAR_SLACK
    roomy, _ = ndimage.label(clearance >= inflation, structure=np.ones((3, 3), dtype=bool))
    start_label = roomy[start_rows[0], start_cols[0]]
    footprint = (roomy == start_label) if start_label else np.zeros_like(occupied)
    return termination, belief, footprint, monitor


def _check(result, honest: bool = True) -> None:
    """The guarantees of the module docstring for one episode (``honest``: and the tested claim)."""
    termination, belief, footprint, monitor = result
    assert monitor.violations == 0, f"the pack was split by a true wall at {monitor.violations} instants"
    assert termination in (TARGET_REACHED, NO_REACHABLE_FRONTIER, FRONTIER_FAILED), f"ended with {termination!r}"
    if honest and termination != TARGET_REACHED:
        unknown = footprint & ~belief.known
        assert not unknown.any(), f"{termination}: {np.count_nonzero(unknown)} footprint-reachable cells never seen"


@pytest.mark.slow
@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 12), st.sampled_from(WALL_AWARE))
def test_wall_aware_planning_keeps_true_links_and_every_run_ends(seed, count, boxes, model):
    """Derandomised: the same draws on every run, so that the suite is reproducible."""
    result = _episode(seed, count, boxes, model)
    if result is not None:
        _check(result, honest=False)


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "count", "boxes"), [(221, 2, 5), (62020, 3, 5), (753513, 5, 6), (538143, 2, 7)])
def test_the_known_stalls_end(seed, count, boxes):
    """Draws that stalled or gave up before the rules of ``planner/sight.py``: 221 (the pack
    held still in frontier mode for good at 65 % of its footprint, a robot linked round a
    corner its chain could not follow), 62020 (a chain hop and its retreat, back and forth),
    753513 (a gather undone by the next DFS, the convoy's full step cutting a corner its
    shorter steps clear), 538143 (a merge walking a robot away from the gap it was linked
    through, and the retreat walking it back, until the iteration limit)."""
    result = _episode(seed, count, boxes)
    assert result is not None
    _check(result)


@pytest.mark.slow
def test_a_known_early_end():
    """Draw 258 ended 'no reachable frontier' with 333 footprint-reachable cells unknown under the
    union outline (a strict xfail until the sixth session): the roadmap's mitred corners
    (``planner/outline.py``, mitre_limit 2) closed the diagonal gap between two wall ends that the
    round footprint counts as open. With the traced outline, the default since then, the
    simplified outline leaves that gap open and the pack reaches its target. Mitred corners can
    still close such a gap elsewhere; a bevel (mitre_limit 1) would not, but costs the planning
    iteration about 10 % (README, "Liveness"). Tenth session: under the rate pricing of Algorithm 2
    (the coverage-speed default) the pack took another route and ended 'no reachable frontier' at
    its 26th call with 391 footprint cells unseen: the mitres of the wall end at (64, 62) and of the
    wall end at (72, 71), 12 cells apart diagonally, overlapped. Since then the claim is verified on a
    bevelled roadmap before it is made (``planner/honest.py``, ``verify_unreachable``): the frontier
    is reachable there, the planner plans on the bevel from then on, and the pack reaches its target
    (77 calls, 0 violations)."""
    result = _episode(258, 2, 4)
    assert result is not None
    _check(result)
