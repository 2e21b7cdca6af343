"""The fixed-base baseline on the external-node seam plans exactly as the subclass it replaced.

``fixed_base_golden.json`` holds every plan (targets, tree, mode, root) of a few short
episodes, recorded with the fixed-base planner of before issue #12 (a ``PackPlanner``
subclass with four overridden private methods). The planner now hands one fixed
external node to the pack planner's public ``plan``; the plans must not change.

Regenerated once, for issue #16: trajopt now holds the links to the base in transit too
(``trajopt.NodeMotion``), which changes some timings and so later plans; with the base's
links left out of trajopt the plans were the old golden's to the last digit (checked
when the file was regenerated). Regenerated again in the sixth session, for two intended
changes: the traced obstacle outline became the default (``[planner] outline``, issue #14),
and under a fixed base a chain plan that moves nobody is refused so the pack draws in
(issue #11's base-centre stall). Regenerated in the seventh session: the DFS admission tests
the spacing exactly where its samples could miss a dip (``planner/motion.py``,
``spaced_exactly``), and a robot a hair inside an inflated obstacle may leave along its way
(``planner/distances.py``), both issue #11's wedge fixes; only the ``empty-4`` case changed.
Regenerated in the ninth session: a point a hair outside the roadmap's outline that a strip along
an edge cuts off from every graph vertex now plans from a push further out (``Roadmap.escape``,
issue #11's convoy/rewind wedge); only the ``dense-5`` case changed, from iteration 5.

Regenerate (only for an intended change of behaviour, and say so in the commit):
``PACKEXPLORE_REGENERATE_GOLDEN=1 pytest tests/planner/baselines/test_fixed_base_identity.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare

GOLDEN = Path(__file__).with_name("fixed_base_golden.json")

CASES: dict[str, dict[str, dict[str, Any]]] = {
    "sparse-3": {"map": {"width": 160, "height": 160, "generator": "sparse", "seed": 2}, "pack": {"count": 3},
                 "run": {"max_iterations": 40}},
    "dense-5": {"map": {"width": 128, "height": 128, "generator": "dense", "seed": 5}, "pack": {"count": 5},
                "run": {"max_iterations": 20}},
    "empty-4": {"map": {"width": 160, "height": 160, "generator": "empty", "seed": 1}, "pack": {"count": 4},
                "run": {"max_iterations": 30}},
}  # fmt: skip
"""Short fixed-base episodes: a sparse and a dense map, and an open one the tether limits."""


def trace(case: str) -> list[dict[str, Any]]:
    """Every plan of the fixed-base episode ``case``, as JSON values (floats exact)."""
    tables = {table: dict(values) for table, values in CASES[case].items()}
    tables["run"].update(planner="fixed-base", coverage_target=0.95)
    episode = Episode(prepare(load_scenario("paper-sparse").replace(**tables)))
    plans: list[dict[str, Any]] = []
    plan = episode.planner.plan

    def watched(*args: Any) -> Any:
        result = plan(*args)
        plans.append({"targets": result.targets.tolist(), "tree_edges": result.tree_edges.tolist(),
                      "mode": result.mode, "start_robot": result.start_robot,
                      "link_range": result.link_range, "candidates": len(result.candidates)})  # fmt: skip
        return result

    episode.planner.plan = watched  # type: ignore[method-assign]
    episode.run()
    return plans


def _golden() -> dict[str, list[dict[str, Any]]]:
    if os.environ.get("PACKEXPLORE_REGENERATE_GOLDEN"):
        GOLDEN.write_text(json.dumps({case: trace(case) for case in CASES}) + "\n", encoding="utf-8")
    return json.loads(GOLDEN.read_text(encoding="utf-8"))


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_fixed_base_plans_as_before_the_seam(case: str) -> None:
    expected = _golden()[case]
    plans = trace(case)
    assert len(plans) == len(expected)
    for iteration, (plan, before) in enumerate(zip(plans, expected, strict=True)):
        assert plan["mode"] == before["mode"], iteration
        assert plan["start_robot"] == before["start_robot"], iteration
        assert plan["tree_edges"] == before["tree_edges"], iteration
        assert plan["candidates"] == before["candidates"], iteration
        np.testing.assert_array_equal(plan["targets"], before["targets"], err_msg=f"iteration {iteration}")
        assert plan["link_range"] == before["link_range"], iteration
