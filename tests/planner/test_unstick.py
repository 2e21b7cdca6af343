"""``planner/unstick.py``'s creep rule: a root whose DFS only creeps (no robot moves ``MIN_STEP``)
does not stand in for a root that moves the pack (issue #11, soak 11's dense 2929: the first creep
of 0.03 units was taken, for 14 iterations in a row, over roots that moved the pack)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.config import PlannerConfig
from planner.convoy import MIN_STEP
from planner.interface import PackPlan
from planner.unstick import creeping, unstick

POSITIONS = np.array([[10.0, 10.0], [20.0, 10.0], [30.0, 10.0]])


def _plan(moves: list[float], start: int = 0) -> PackPlan:
    """The pack's plan moving robot k by ``moves[k]`` along x."""
    targets = POSITIONS + np.column_stack([moves, np.zeros(len(moves))])
    paths = [np.array([p, t]) for p, t in zip(POSITIONS, targets, strict=True)]
    return PackPlan(targets, paths, np.array([[0, 1], [1, 2]]), "dfs", None, 20.0, start_robot=start)


class _Placement:
    """A stand-in whose DFS from each (root, fractions) attempt returns the next scripted plan."""

    def __init__(self, plans: list[PackPlan]) -> None:
        self.plans = list(plans)

    def dfs_plan(self, round_: Any, start: int, fractions: Any) -> tuple[PackPlan, float]:
        return (self.plans.pop(0) if self.plans else _plan([0.0, 0.0, 0.0], start)), 0.0


def _round() -> Any:
    return SimpleNamespace(positions=POSITIONS, settled=POSITIONS)


HELD = _plan([0.0, 0.0, 0.0])


def test_a_creep_does_not_stand_in_for_a_root_that_moves() -> None:
    creep, real = _plan([0.0, 0.03, 0.0], 1), _plan([5.0, 5.0, 0.0], 2)
    plan, moved = unstick(_Placement([creep, real]), _round(), HELD, skip_creeps=True)  # type: ignore[arg-type]
    assert moved and not creeping(plan, POSITIONS)
    assert np.allclose(plan.targets, real.targets)
    # without the rule (pack-paper) the creep is taken, as before
    plan, moved = unstick(_Placement([creep, real]), _round(), HELD)  # type: ignore[arg-type]
    assert moved and np.allclose(plan.targets, creep.targets)


def test_the_creep_is_kept_when_no_root_moves_the_pack() -> None:
    creep = _plan([0.0, 0.03, 0.0], 1)
    plan, moved = unstick(_Placement([creep]), _round(), HELD, skip_creeps=True)  # type: ignore[arg-type]
    assert moved and np.allclose(plan.targets, creep.targets)
    plan, moved = unstick(_Placement([]), _round(), HELD, skip_creeps=True)  # type: ignore[arg-type]
    assert not moved and plan is HELD


MOVE = st.one_of(st.just(0.0), st.floats(0.0, MIN_STEP * 0.99), st.floats(MIN_STEP, 30.0))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(MOVE, min_size=3, max_size=3), min_size=0, max_size=5))
def test_unstick_moves_the_pack_whenever_a_root_does(scripted: list[list[float]]) -> None:
    plans = [_plan(moves, k % 3) for k, moves in enumerate(scripted)]
    plan, moved = unstick(_Placement(plans), _round(), HELD, skip_creeps=True)  # type: ignore[arg-type]
    real = [p for p in plans if not creeping(p, POSITIONS)]
    if real:
        assert np.allclose(plan.targets, real[0].targets)  # the first root that moves the pack
    old, old_moved = unstick(_Placement(plans), _round(), HELD)  # type: ignore[arg-type]
    assert moved == old_moved  # the rule changes which move, never whether the pack moves
    if not real:
        assert np.allclose(plan.targets, old.targets)  # nothing moves the pack: as before


def test_the_rule_is_opt_in_and_pinned_off_in_pack_paper() -> None:
    from planner.interface import make_planner
    from planner.spec import PackSpec

    spec, rng = PackSpec(40.0, 20.0, 1.0), np.random.default_rng(0)
    assert not make_planner("pack", PlannerConfig(), spec, rng)._skips_creeps  # type: ignore[attr-defined]
    assert make_planner("pack", PlannerConfig(skip_creeps=True), spec, rng)._skips_creeps  # type: ignore[attr-defined]
    paper = make_planner("pack-paper", PlannerConfig(skip_creeps=True), spec, rng)
    assert not paper._skips_creeps  # type: ignore[attr-defined]
