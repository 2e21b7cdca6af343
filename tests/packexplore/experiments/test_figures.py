"""``packexplore figures``: the files, from a tiny results table made by hand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from packexplore.chart import capped_spread, reached_by
from packexplore.cli import main
from packexplore.figures import FIGURES, iterations_to
from packexplore.sweep import ResultsTable


def _row(planner: str, robots: int, rc: float, seed: int, reached: int | None) -> dict:
    iterations = reached if reached is not None else 3000
    trace = [min(1.0, i / iterations) for i in range(iterations + 1)]
    return {
        "key": f"{planner}|paper-sparse|N{robots}|rc{rc:g}|s{seed}", "planner": planner, "scenario": "paper-sparse",
        "robots": robots, "rc": rc, "seed": seed, "status": "ok", "iterations": iterations, "it50": iterations // 2,
        "it80": reached, "it90": reached, "coverage_final": 0.95,
        "connectivity_violations": 3 * (planner == "frontier"),
        "wall_s": 1.0, "stalls": 7 if planner == "population" else None, "coverage_trace": json.dumps(trace),
    }  # fmt: skip


def test_the_figure_command_draws_every_figure_and_the_table(tmp_path: Path):
    results = tmp_path / "results.csv"
    table = ResultsTable(results)
    for seed in (0, 1):
        for robots in (2, 5, 7, 10, 14):
            for rc in (30.0, 35.0, 40.0):
                table.append(_row("pack", robots, rc, seed, 200 - 10 * robots + seed))
        for rc in (30.0, 35.0, 40.0):
            table.append(_row("population", 5, rc, seed, None if seed else 2000))
        table.append(_row("frontier", 5, 35.0, seed, 50))
    table.append({"key": "broken", "planner": "pack", "status": "error", "error": "ValueError: boom"})
    out = tmp_path / "figures"
    assert main(["figures", str(results), "--out", str(out)]) == 0
    for name in FIGURES:
        path = out / f"{name}.png"
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size < 1_000_000
    text = (out / "table.md").read_text(encoding="utf-8")
    assert "## Fig. 5" in text and "## Fig. 8" in text
    assert "≥ 2500 ± 500 (1/2 cut)" in text  # a censored population run is a lower bound
    assert "| frontier | paper-sparse | 5 | 35 | 2 |" in text
    assert "1 failed" in text


@pytest.mark.parametrize(("fmt", "head"), [("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_figures_come_in_the_format_asked_for_and_the_same_rows_give_the_same_bytes(tmp_path: Path, fmt, head):
    results = tmp_path / "results.csv"
    table = ResultsTable(results)
    for robots in (2, 5):
        table.append(_row("pack", robots, 35.0, 0, 100))
    drawn = []
    for out in (tmp_path / "a", tmp_path / "b"):
        assert main(["figures", str(results), "--out", str(out), "--format", fmt]) == 0
        drawn.append({name: (out / f"{name}.{fmt}").read_bytes() for name in FIGURES})
    assert all(data.startswith(head) for data in drawn[0].values())
    assert drawn[0] == drawn[1]


def test_no_error_bar_runs_above_the_cap():
    mean, std, cap = np.array([2900.0, 100.0]), np.array([300.0, 20.0]), np.array([3000.0, 3000.0])
    lower, upper = capped_spread(mean, std, cap)
    assert (mean + upper <= cap).all() and upper[1] == 20.0 and (lower == std).all()


def test_reached_by_is_the_kaplan_meier_share_of_runs_at_the_level():
    # two runs reach it at 10 and 30; one is cut at 20 (it might have, later); one cut at 50
    times, share = reached_by([10, None, 30, None], [10, 20, 30, 50])
    assert times.tolist() == [0.0, 10.0, 30.0, 50.0]
    # at 10: 1 of 4 at risk; at 30: 1 of the 2 still at risk (the one cut at 20 left the count)
    assert share.tolist() == pytest.approx([0.0, 0.25, 1 - 0.75 * 0.5, 1 - 0.75 * 0.5])
    assert reached_by([None, None], [3000, 3000])[1].max() == 0.0  # a censored baseline stays at 0


def test_censored_runs_count_as_lower_bounds():
    rows = [{"it80": 10, "iterations": 50}, {"it80": None, "iterations": 30}]
    stat = iterations_to(rows, "0.8")
    assert (stat.mean, stat.censored, stat.runs) == (20.0, 1, 2)
    assert stat.text().startswith("≥ 20")


def test_a_missing_results_file_is_one_line_and_status_2(tmp_path: Path, capsys):
    assert main(["figures", str(tmp_path / "none.csv"), "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0


def test_the_base_speed_figure_is_coverage_over_sim_time(tmp_path: Path, monkeypatch):
    import packexplore.figures as figures

    results = tmp_path / "results.csv"
    table = ResultsTable(results)
    for speed, seconds in ((0.0, 1.0), (5.0, 3.0)):  # seconds per iteration
        row = _row("pack", 5, 35.0, 1, 10)
        row.update(key=f"pack|convoy-sparse|N5|rc35|s1|base{speed:g}", scenario="convoy-sparse",
                   time_trace=json.dumps([seconds * i for i in range(11)]))  # fmt: skip
        table.append(row)
    drawn: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    plot = figures.plt.Axes.plot

    def spy(axes, *args, **kwargs):  # every line the figure draws, by label
        if "label" in kwargs:
            drawn[kwargs["label"]] = (np.asarray(args[0]), np.asarray(args[1]))
        return plot(axes, *args, **kwargs)

    monkeypatch.setattr(figures.plt.Axes, "plot", spy)
    out = tmp_path / "figures"
    assert main(["figures", str(results), "--out", str(out)]) == 0
    assert (out / "base_speed.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    times, fixed = drawn["base 0 map units/s"]
    assert times[-1] == pytest.approx(10.0) and fixed[-1] == pytest.approx(100.0)  # 10 iterations in 10 s
    times, moving = drawn["base 5 map units/s"]
    assert times[-1] == pytest.approx(30.0)  # the run's sim time, not its iterations
    assert moving[np.searchsorted(times, 15.0)] == pytest.approx(50.0, abs=1.0)  # 5 of 10 iterations by 15 s


def test_a_planner_whose_runs_never_reach_90_percent_still_gets_its_metrics_panel(tmp_path: Path):
    """The metrics figure once raised IndexError when every run of a planner lacked T_90
    (fixed-base on paper-quick): its group had no points, and an empty mask indexed as float."""
    results = tmp_path / "results.csv"
    table = ResultsTable(results)
    for robots in (3, 5):
        table.append(_row("pack", robots, 35.0, 0, 100) | {"t90_s": 500.0, "overlap_ratio": 1.5})
        table.append(_row("fixed-base", robots, 35.0, 0, None) | {"t90_s": None, "overlap_ratio": 1.0})
    out = tmp_path / "figures"
    assert main(["figures", str(results), "--out", str(out)]) == 0
    assert (out / "metrics.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
