"""The field's metrics (sim/metrics.py): per-robot masks, overlap ratio, times to coverage."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.types import Scan
from planner.belief import BeliefMap
from sim.loop import Episode
from sim.metrics import ExplorationMetrics
from sim.scenario import load_scenario
from sim.setup import prepare


def _fan(centre: tuple[float, float], reach: float, size: tuple[int, int] = (80, 50), rays: int = 64) -> Scan:
    """``rays`` rays of length ``reach`` from ``centre``, stopped by the map's edge as by the
    boundary walls (a hit there), so that, as in a run, no ray leaves the map."""
    angles = np.arange(rays) * (2 * np.pi / rays)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    origins = np.tile(np.asarray(centre, float), (rays, 1))
    with np.errstate(divide="ignore"):
        to_edge = np.where(directions > 0, (np.asarray(size) - origins) / directions,
                           np.where(directions < 0, -origins / directions, np.inf)).min(axis=1)  # fmt: skip
    length = np.minimum(reach, to_edge)
    return Scan(origins, origins + length[:, None] * directions, to_edge < reach)


def _joined(*scans: Scan) -> Scan:
    return Scan(*(np.concatenate([getattr(s, name) for s in scans]) for name in ("origins", "endpoints", "hits")))


def test_two_robots_seeing_the_same_cells_overlap_once_and_far_apart_not_at_all():
    reachable = np.ones((60, 120), dtype=bool)
    same = ExplorationMetrics(2, 120, 60, reachable)
    same.apply_scan(_joined(_fan((30, 30), 10, (120, 60)), _fan((30, 30), 10, (120, 60))))
    assert same.overlap_ratio() == pytest.approx(1.0)
    assert same.coverage_per_robot()[0] == same.coverage_per_robot()[1] > 0
    apart = ExplorationMetrics(2, 120, 60, reachable)
    apart.apply_scan(_joined(_fan((20, 30), 10, (120, 60)), _fan((90, 30), 10, (120, 60))))
    assert apart.overlap_ratio() == 0.0
    assert ExplorationMetrics(2, 120, 60, reachable).overlap_ratio() is None  # nothing explored yet


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(1, 79), st.floats(1, 49), st.floats(0.5, 30)), min_size=3, max_size=3),
    st.integers(1, 4),
)
def test_the_masks_union_is_what_the_team_map_explored(robots, scans):
    """Each mask is its robot's rays alone, cell for cell as the team map marks them,
    so their union is the team's explored set, and the metrics follow their definitions."""
    reachable = np.ones((50, 80), dtype=bool)
    reachable[:, :5] = False
    metrics = ExplorationMetrics(len(robots), 80, 50, reachable)
    team = BeliefMap.empty(80, 50)
    alone = [BeliefMap.empty(80, 50) for _ in robots]
    for step in range(scans):
        fans = [_fan((x, (y + 3 * step) % 49 + 0.5), reach) for x, y, reach in robots]
        scan = _joined(*fans)
        team.apply_scan(scan)
        metrics.apply_scan(scan)
        for belief, fan in zip(alone, fans, strict=True):
            belief.apply_scan(fan)
    explored = metrics.explored()
    assert np.array_equal(explored.any(axis=0), team.known)
    for mask, belief in zip(explored, alone, strict=True):
        assert np.array_equal(mask, belief.known)
    counts = [int(np.count_nonzero(belief.known & reachable)) for belief in alone]
    union = int(np.count_nonzero(team.known & reachable))
    assert metrics.coverage_per_robot() == pytest.approx([count / reachable.sum() for count in counts])
    assert metrics.overlap_ratio() == pytest.approx(sum(counts) / union - 1 if union else None)


def test_a_run_reports_the_times_path_and_overlap_consistently():
    scenario = load_scenario("paper-sparse").replace(run={"max_iterations": 400, "coverage_target": 0.9})
    episode = Episode(prepare(scenario))
    summary = episode.run()
    assert summary.termination == "coverage target reached"
    assert summary.iterations_to_coverage["0.9"] == summary.iterations
    # the target is the 90 % level here: both times are the run's end
    assert summary.t90_s == summary.t_total_s == summary.sim_time
    assert summary.path_length_90 == pytest.approx(summary.path_length_total)
    per_robot = summary.coverage_per_robot
    assert len(per_robot) == summary.robots
    assert summary.coverage_std == pytest.approx(float(np.std(per_robot)))
    assert summary.overlap_ratio == pytest.approx(sum(per_robot) / summary.coverage_final - 1)
    assert 0 < summary.overlap_ratio < summary.robots - 1
    union = episode.metrics.explored().any(axis=0)
    assert np.array_equal(union, episode.belief.known)


def test_a_run_cut_before_the_target_has_no_total_time():
    summary = Episode(prepare(load_scenario("paper-sparse").replace(run={"max_iterations": 5}))).run()
    assert summary.termination == "max iterations"
    assert summary.t_total_s is None and summary.t90_s is None and summary.path_length_90 is None
    assert summary.overlap_ratio is not None and summary.coverage_std is not None


def test_masks_past_the_memory_budget_are_not_kept_and_their_fields_are_null(monkeypatch):
    import sim.metrics

    monkeypatch.setattr(sim.metrics, "MASK_CELL_BUDGET", 1000)
    summary = Episode(prepare(load_scenario("paper-sparse").replace(run={"max_iterations": 2}))).run()
    assert summary.coverage_per_robot == [] and summary.overlap_ratio is None and summary.coverage_std is None
    assert summary.iterations == 2 and summary.coverage_final > 0  # the run itself is unchanged
