"""The liveness fallback (``planner/rewind.py``) on random worlds, in the teleport loop.

With K = ``rewind_after`` set low and no growth counting as progress, the fallback plans most
moves. Every move it plans must keep
every tree link within the transit range at every synchronous sample, and on a map that has not
changed its potential must fall: a rewind step pops a recorded move, a convoy step shortens the
head's route to the goal, and a goal it gives up is tried (``module docstring``).
"""

from __future__ import annotations

from contextlib import nullcontext
from unittest.mock import patch

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from core.polyline import path_length
from planner.belief import OCCUPIED, BeliefMap
from planner.config import PlannerConfig
from planner.convoy import MIN_STEP, retreat_move
from planner.motion import synchronous_samples
from planner.pack import PackPlanner
from planner.spec import PackSpec
from planner.walkback import bottleneck_tree, stretched
from tests.planner.test_liveness import COMM, RADIUS, SENSING, SIZE, _clearance, _jump, _starts
from tests.planner.worlds import grid_scan, random_boxes

ITERATIONS = 60


def _links_hold(plan, transit_range: float) -> bool:
    samples = np.stack([synchronous_samples(path) for path in plan.paths])  # (N, S, 2)
    for up, down in plan.tree_edges:
        if np.linalg.norm(samples[up] - samples[down], axis=1).max() > transit_range + 1e-6:
            return False
    return True


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# a timed step walked back to a start where a link of the move's tree was 29.90 > 28.2 (issue #11)
@example(seed=160227, count=4, boxes=3, after=2, split=False, exact=False)
@example(seed=362881, count=2, boxes=2, after=3, split=False, exact=False)  # the map changed, not its count
@given(st.integers(0, 10**6), st.integers(2, 5), st.integers(2, 9), st.integers(1, 3), st.booleans(), st.booleans())
def test_the_fallback_keeps_every_link_and_its_potential_falls(seed, count, boxes, after, split, exact):
    """With ``split`` every rewind step goes robot by robot (``walkback.py``): the one-piece walk back
    is refused as the full loop's trajectory stage refuses it. With ``exact`` (``exact_spacing``) no
    rewind step the fallback times itself brings two robots closer than the spacing or than they stand."""
    with patch("planner.rewind.retreat_move", return_value=None) if split else nullcontext():
        _fallback_run(seed, count, boxes, after, exact)


def test_a_walk_back_never_stretches_a_link_past_the_transit_range():
    """The seed-160227 case of the test above, as it stood: a DFS moved robot 0 from 29.90 of robot 1
    (the pack joined through robot 3) to 10 of it, on a tree with the link 1-0. Walking that move back
    on its tree would stretch the link past the transit range, to 0.1 under R_c; the pack's minimum
    spanning tree where it stood holds within it, and that walk back is admitted."""
    now = np.array([[60.66, 35.8], [53.71, 42.99], [56.36, 71.01], [68.5, 21.5]])
    start = np.array([[74.5, 21.5], *now[1:]])
    paths = [np.array([start[0], now[0]]), *(point[None] for point in now[1:])]
    edges = np.array([[1, 0], [0, 3], [1, 2]])
    transit = COMM * (1 - PlannerConfig().transit_margin)
    model = PackSpec(COMM, SENSING, RADIUS).model()
    assert stretched(now, start, edges, transit)
    assert retreat_move(now, start, paths, transit, model, 0.0, edges) is None
    held = bottleneck_tree(start)
    assert not stretched(now, start, held, transit)
    move = retreat_move(now, start, paths, transit, model, 0.0, held)
    assert move is not None and np.allclose(move.targets, start)


def test_the_fallback_does_not_record_its_own_gather():
    """With no chain to a goal and every rewind step refused, the record is dropped and the fallback
    gathers; a gather it recorded would be walked back by the next rewind step, and on dense 8476
    (soak 5 draw 23) the two alternated for ever. ``_fallback_run`` asserts each gather left the
    record as it was; the patches make gathers happen (the property test's packs are sound)."""
    gathers: list[int] = []
    with (
        patch("planner.rewind.convoy_chain", return_value=None),
        patch("planner.rewind.retreat_move", return_value=None),
        patch("planner.rewind.Rewind._timed_back", return_value=None),
        patch("planner.rewind.Rewind._split_back", return_value=None),
    ):
        for seed in range(6):
            _fallback_run(1000 + seed, 4, 4, 1, gathers=gathers)
    assert gathers, "no world reached a gather of the fallback"


def _spaced_at_samples(plan, spacing: float) -> bool:
    samples = np.stack([synchronous_samples(path) for path in plan.paths])  # (N, S, 2)
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=3)  # (N, N, S)
    np.einsum("iis->is", gaps)[:] = np.inf
    return bool(np.all(gaps.min(axis=2) >= np.minimum(spacing, gaps[..., 0]) - 1e-9))


def _fallback_run(
    seed: int, count: int, boxes: int, after: int, exact: bool = False, gathers: list[int] | None = None
) -> None:
    """``gathers``: the record's size after each gather of the fallback, appended to."""
    gathers = [] if gathers is None else gathers
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=36)
    clearance = _clearance(occupied)
    starts = _starts(clearance, count, rng)
    if starts is None:
        return
    planner = PackPlanner(PlannerConfig(rewind_after=after, exact_spacing=exact), PackSpec(COMM, SENSING, RADIUS))
    rewind = planner.rewind
    rewind.growth = np.inf  # every window of K iterations counts as flat: the fallback plans most moves
    belief = BeliefMap.empty(SIZE, SIZE)
    positions = starts.copy()
    last = None  # (map, tried, phase, measure) of the previous fallback plan
    carried = False  # whether the previous plan's move was carried out in full
    for _iteration in range(ITERATIONS):
        belief.apply_scan(grid_scan(occupied, positions, SENSING))
        # the map: a hit also turns a FREE cell OCCUPIED (seed 362881: a wall seen on the convoy's
        # route, the known count unchanged); both counts only grow, so equal counts are an equal map
        known = (int(np.count_nonzero(belief.known)), int(np.count_nonzero(belief.cells == OCCUPIED)))
        plan = planner.plan(belief, positions)
        if plan.termination is not None:
            break
        if rewind.phase is not None and rewind.motion == "gather":
            # a gather of the fallback is not recorded: the next rewind step would walk it back, and the
            # two alternated for ever (issue #11, soak 5 draw 23, dense 8476)
            kept = [move for move in rewind._moves if all(a is b for a, b in zip(move.paths, plan.paths, strict=True))]
            assert not kept, "the fallback recorded its own gather"
            gathers.append(len(rewind._moves))
        if rewind.phase is not None and planner.motion in ("rewind", "convoy"):
            # every move of the fallback keeps every link at every synchronous sample, but a rewind step
            # that check refused, which is left to the trajectory stage to time: its links hold at both ends
            if planner.motion == "rewind" and rewind.timed:
                ends = [np.stack([path[0] for path in plan.paths]), plan.targets]
                for up, down in plan.tree_edges:
                    gaps = [np.linalg.norm(end[up] - end[down]) for end in ends]
                    assert max(gaps) <= planner.transit_range + 1e-6, "a timed rewind step ends beyond the range"
            else:
                assert _links_hold(plan, planner.transit_range), f"a {planner.motion} move stretched a link"
            if exact and planner.motion == "rewind" and not rewind.timed:
                assert _spaced_at_samples(plan, planner.min_separation), "a rewind step closed in on a pair"
            route = plan.leader_path
            # a rewind step walked back in one piece ends where its move started, which is then popped;
            # one walked robot by robot shortens the robots' path distances to where they head
            measure = (len(rewind._moves), rewind.left) if planner.motion == "rewind" else path_length(route)
            state = (known, len(rewind._tried), planner.motion, measure)
            # on the same map, with the same goals tried and in the same phase, after a move the
            # teleport carried out in full (its guard may stop a robot short of a true obstacle)
            if last is not None and last[:3] == state[:3] and carried:
                if planner.motion == "rewind":
                    depth, left = measure
                    assert depth <= last[3][0], "a rewind step that walked back no recorded move"
                    if depth == last[3][0]:
                        assert left <= last[3][1] - MIN_STEP + 1e-6, "a rewind step that did not get closer"
                else:
                    assert measure <= last[3] - MIN_STEP + 1e-6, "the convoy's head did not get closer"
            last = state
        else:
            last = None
        positions = _jump(clearance, plan.paths)
        carried = bool(np.abs(positions - plan.targets).max() <= 1e-6)


def test_an_unspaced_convoy_does_not_walk_the_fallbacks_own_convoy_step_back():
    """A sound pack whose convoy has no spaced step toward a new goal walks a recorded move back
    first, but not the fallback's own convoy step: walking that back put the pack where the convoy to
    the next goal again made one step and no more, so every frontier goal cost a step out and a step
    back (an office map_saver map at scale 0.75, N 8: coverage flat at 0.31 for 90 iterations)."""
    from planner.interface import PackPlan
    from planner.rewind import Rewind

    fields = {"step_radius": COMM, "min_separation": 2 * RADIUS + 1, "transit_range": COMM}
    placement = type("FakePlacement", (), fields)()
    rewind = Rewind(PlannerConfig(), PackSpec(COMM, SENSING, RADIUS), placement)
    start = np.array([[10.0, 10.0], [20.0, 10.0]])
    targets = start + [5.0, 0.0]
    step = PackPlan(targets, [np.array([a, b]) for a, b in zip(start, targets, strict=True)],
                    np.array([[0, 1]]), "frontier", None, COMM)  # fmt: skip
    goals = iter([np.array([60.0, 10.0]), *(np.array([60.0, 10.0 + 10 * k]) for k in range(1, 9))])
    chain = type("FakeChain", (), {"order": [0, 1], "trails": [np.array([[15.0, 10.0], [60.0, 10.0]])] * 2})()
    walked_back: list[bool] = []
    with (
        patch("planner.rewind.explored", return_value=False),
        patch("planner.rewind.reachable", return_value=True),
        patch("planner.rewind.nearest_goal", side_effect=lambda *_args: next(goals)),
        patch("planner.rewind.convoy_chain", return_value=chain),
        patch.object(Rewind, "_package", return_value=step),
        patch.object(Rewind, "_rewind", side_effect=lambda _round: walked_back.append(True)),
        patch("planner.rewind.convoy_move", side_effect=[object(), *[None] * 8]),
    ):
        round_ = type("FakeRound", (), {"positions": start})()
        rewind.phase = "convoy"
        assert rewind._fallback(round_) is step  # the convoy's one spaced step toward the first goal
        rewind.remember(start, step)
        assert len(rewind._moves) == 1  # the convoy step is on the record
        round_.positions = targets
        rewind._fallback(round_)  # the first goal has no spaced step left: the next goals are tried
    assert not walked_back, "the fallback walked its own convoy step back"
