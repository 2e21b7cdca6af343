"""A DFS plan that moves nobody hands over to Algorithm 3 at once (``PackPlanner._plan_once``).

Such a plan sees nothing new, so the next call would see the same map from the same places and
plan the same hold: waiting out the K-stall rule only idles (issue #11, office 1876: 5 idle
iterations after each failed frontier goal)."""

from __future__ import annotations

import numpy as np

import planner.pack as pack
from planner.belief import BeliefMap
from tests.planner.test_pack import CONFIG, SPEC


def test_a_still_dfs_plan_hands_over_on_the_next_call(monkeypatch) -> None:
    belief = BeliefMap.empty(200, 200)
    positions = np.array([[100.0, 100.0], [120.0, 100.0]])
    planner = pack.PackPlanner(CONFIG, SPEC)
    # the DFS finds a placement worth going to, but it moves nobody, and nothing unsticks it
    held = lambda round_: (planner.placement.hold(round_, 0, "dfs", None), 1e9)  # noqa: E731
    monkeypatch.setattr(planner.placement, "dfs_plan", held)
    monkeypatch.setattr(pack, "unstick", lambda placement, round_, plan, *rest: (plan, False))
    first = planner.plan(belief, positions)
    assert first.mode == "dfs" and np.allclose(first.targets, positions)
    second = planner.plan(belief, positions)
    assert second.mode in ("frontier", "done")  # not K - 1 more held DFS iterations
