"""The published paper rows still belong to the code: a key added with a default that changes
nothing must leave every resolved scenario, hence every stored ``scenario_hash``, as it was
(``sim.scenario.HIDDEN_DEFAULTS``); otherwise a resumed sweep would re-run all 310 rows and
``results diff`` would match none of them."""

from __future__ import annotations

from pathlib import Path

from packexplore.experiments import preset_grids
from packexplore.results import read_rows
from packexplore.sweep import plan_tasks

PUBLISHED = Path(__file__).resolve().parents[3] / "docs" / "results" / "paper" / "results.parquet"


def test_every_published_row_keeps_its_scenario_hash() -> None:
    tasks = plan_tasks(preset_grids("paper"))
    rows = read_rows(PUBLISHED)
    assert len(rows) == len(tasks)
    changed = [row["key"] for row in rows if tasks[row["key"]]["scenario_hash"] != row["scenario_hash"]]
    assert not changed, f"{len(changed)} published rows no longer match their scenario, e.g. {changed[:3]}"
