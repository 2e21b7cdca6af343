"""The loop under a wall-aware comm model: who judges with what, end to end (issue 15)."""

from __future__ import annotations

import numpy as np

from core.comm import KnownSightModel, LineOfSightModel, PathLossModel
from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare


def _office(**comm: object):
    return load_scenario("office-line-of-sight").replace(comm=comm, run={"max_iterations": 6})


def test_the_monitor_judges_the_true_walls_and_the_planner_the_known_cells():
    episode = Episode(prepare(_office(model="line-of-sight")))
    assert isinstance(episode.monitor.model, LineOfSightModel)
    assert len(episode.monitor.model.crossings.pieces) > 0  # the world's walls
    summary = episode.run()
    assert isinstance(episode.planner.comm_model, KnownSightModel)  # rebuilt on the belief every plan
    assert summary.connectivity_violations == 0 and summary.min_link_margin > 0
    assert summary.comm_model == {"name": "line-of-sight", "monitor": "line-of-sight", "margin_unit": "map units"}


def test_monitor_model_judges_a_disc_plan_by_path_loss_and_the_summary_says_so():
    disc = Episode(prepare(_office(model="disc"))).run()
    episode = Episode(prepare(_office(model="disc", monitor_model="path-loss", wall_loss_db=30.0)))
    assert isinstance(episode.monitor.model, PathLossModel)
    judged = episode.run()
    assert judged.comm_model == {"name": "disc", "monitor": "path-loss", "margin_unit": "dB", "exponent": 2.5,
                                 "wall_loss_db": 30.0, "thickness_loss_db": 10.0, "threshold_db": 0.0}  # fmt: skip
    # the same plan and motion as the disc's own run, only judged differently
    assert judged.path_length_per_robot == disc.path_length_per_robot and judged.sim_time == disc.sim_time
    assert np.isfinite(judged.min_link_margin) and judged.min_link_margin != disc.min_link_margin
