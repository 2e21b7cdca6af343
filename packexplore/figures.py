"""``packexplore figures RESULTS --out DIR [--format png|pdf|svg]``: the paper's figures from sweep rows.

Each point is the mean +- std over seeds (one map of the same kind per seed). A run
that never reached the coverage level is *censored* (:mod:`packexplore.chart`): it
counts with its last iteration (a lower bound), the point is an open marker, its bar
stops at the iteration cap, and the table writes the mean as ``>= mean``. Figures are
300 dpi, in the format asked for (PNG by default).

=======
=============== =================================================================
``fig5``        pack: iterations to 90 % coverage vs N, one line per R_c (paper Fig. 5)
``fig6``        pack, R_c 35: coverage vs normalised time, N = 2, 5, 7, 10, 14 (Fig. 6);
                normalised time = iteration / the run's last iteration
``fig8``        population: coverage when its runs ended vs N, per R_c. The paper's Fig. 8
                counts iterations to 80 %, which almost none of our runs reach before the cap,
                so the coverage they did reach is drawn instead of a cap posing as a count
``fig9``        pack vs population, 5 robots: the fraction of runs at 80 % by each iteration
                (Kaplan-Meier; a run cut at the cap counts as "not yet"), per R_c (Fig. 9)
``metrics``     T_90 [s] and the overlap ratio vs N, per planner and R_c (``sim/metrics.py``);
                rows of an earlier layout lack them, and the panel says so
``table.md``    the same numbers, and the frontier / fixed-base baselines
``base_speed``  only with rows of a ``base_speeds`` sweep (issue #16): coverage over sim time
                (the rows' ``time_trace``), one line per base speed, per scenario
=============== =================================================================

One iteration is one planning round, the paper's "time step", for every planner.
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import pyplot as plt
from matplotlib.lines import Line2D

from packexplore.chart import capped_spread, figure_legend, integer_ticks, offsets, reached_by, save
from packexplore.results import LEVEL_COLUMNS

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FIG6_ROBOTS = (2, 5, 7, 10, 14)
FIG6_RC = 35.0
FIG9_ROBOTS = 5
FIGURES = ("fig5", "fig6", "fig8", "fig9", "metrics")
"""The figures' file stems; the suffix is the format."""


@dataclass(frozen=True)
class Stat:
    """Iterations to a coverage level over seeds."""

    mean: float
    std: float
    runs: int
    censored: int
    cap: float = float("inf")
    """The largest iteration limit among the runs (no bar is drawn above it)."""

    def text(self) -> str:
        """``"123 ± 4"``, ``">= 123 ± 4 (2/5 cut)"`` when some runs never got there."""
        core = f"{self.mean:.0f} ± {self.std:.0f}"
        return f"≥ {core} ({self.censored}/{self.runs} cut)" if self.censored else core


def map_label(scenario: str) -> str:
    """``paper-sparse`` for ``paper-sparse`` and for ``.../paper-sparse.toml``."""
    return Path(scenario).stem if scenario.endswith(".toml") else scenario


def iterations_to(rows: Iterable[dict[str, Any]], level: str) -> Stat | None:
    """Mean +- std of the iterations to ``level`` over ``rows``; censored runs count their last iteration."""
    values, censored, caps = [], 0, []
    for row in rows:
        reached = row.get(LEVEL_COLUMNS[level])
        if reached is None:
            censored += 1
            reached = row["iterations"]
        values.append(float(reached))
        caps.append(float(row.get("max_iterations") or row["iterations"]))
    if not values:
        return None
    std = statistics.pstdev(values) if len(values) > 1 else 0.0
    return Stat(statistics.fmean(values), std, len(values), censored, max(caps))


def _ok(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [row for row in rows if row["status"] == "ok"]


def group_by(rows: Iterable[dict[str, Any]], *fields: str) -> dict[tuple[Any, ...], list[dict[str, Any]]]:
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[tuple(row[name] for name in fields)].append(row)
    return dict(sorted(groups.items()))


def _maps(rows: list[dict[str, Any]]) -> list[str]:
    return sorted({row["scenario"] for row in rows})


def _panels(count: int, title: str, rows: int = 1) -> tuple[Figure, list[list[Axes]]]:
    columns = max(count, 1)
    figure, axes = plt.subplots(rows, columns, figsize=(5.2 * columns, 4.2 * rows), squeeze=False)
    figure.suptitle(title, fontsize=10)
    return figure, [list(line) for line in axes]


def _empty(axes: Axes, what: str) -> None:
    axes.text(0.5, 0.5, f"no {what} rows", ha="center", va="center", transform=axes.transAxes)


def _by_robots(rows: list[dict[str, Any]], value: Callable[[list[dict[str, Any]]], Stat | None]
               ) -> tuple[np.ndarray, list[Stat]]:  # fmt: skip
    stats = {n: s for (n,), g in group_by(rows, "robots").items() if (s := value(g)) is not None}
    robots = np.array(sorted(stats), dtype=int)
    return robots, [stats[n] for n in robots]


def _points(axes: Axes, robots: np.ndarray, stats: list[Stat], shift: float, label: str) -> Any:
    """Mean +- std at ``robots + shift``; open markers where runs were cut; bars stop at the cap."""
    mean = np.array([stat.mean for stat in stats])
    std = np.array([stat.std for stat in stats])
    cap = np.array([stat.cap for stat in stats])
    x = robots + shift
    drawn = axes.errorbar(x, mean, yerr=capped_spread(mean, std, cap), marker="o", ms=4, capsize=2.5, lw=1.2,
                          label=label)  # fmt: skip
    # bool even when empty: a float array of no elements cannot index (a group with no value)
    cut = np.array([stat.censored > 0 for stat in stats], dtype=bool)
    axes.plot(x[cut], mean[cut], "o", ms=4, mfc="white", color=drawn[0].get_color(), zorder=5)
    return drawn


def _iterations_vs_robots(rows: list[dict[str, Any]], planner: str, level: str, title: str, path: Path,
                          fmt: str) -> None:  # fmt: skip
    chosen = [row for row in rows if row["planner"] == planner]
    maps = _maps(chosen)
    figure, (panels,) = _panels(len(maps), title)
    if not maps:
        _empty(panels[0], planner)
    handles: list[Any] = []
    for axes, scenario in zip(panels, maps, strict=False):
        groups = group_by([r for r in chosen if r["scenario"] == scenario], "rc")
        drawn_robots = []
        for shift, ((rc,), group) in zip(offsets(len(groups)), groups.items(), strict=True):
            robots, stats = _by_robots(group, lambda g: iterations_to(g, level))
            handles.append(_points(axes, robots, stats, shift, f"R_c = {rc:g} map units"))
            drawn_robots += robots.tolist()
        integer_ticks(axes, drawn_robots)
        axes.set_title(map_label(scenario), fontsize=9)
        axes.set_xlabel("robots N (points of one N are shifted apart)", fontsize=8)
        axes.set_ylabel(f"iterations to {float(level):.0%} coverage\n[planning rounds]", fontsize=8)
        axes.grid(alpha=0.3)
    figure_legend(figure, handles)
    save(figure, path, fmt)


def _coverage_curves(rows: list[dict[str, Any]], path: Path, fmt: str) -> None:
    chosen = [r for r in rows if r["planner"] == "pack" and r["rc"] == FIG6_RC and r["robots"] in FIG6_ROBOTS]
    maps = _maps(chosen)
    figure, (panels,) = _panels(len(maps), f"pack: coverage vs normalised time, R_c = {FIG6_RC:g} (paper Fig. 6)")
    if not maps:
        _empty(panels[0], "pack R_c 35")
    grid = np.linspace(0.0, 1.0, 101)
    for axes, scenario in zip(panels, maps, strict=False):
        for (robots,), group in group_by([r for r in chosen if r["scenario"] == scenario], "robots").items():
            curves = []
            for row in group:
                trace = np.asarray(row["coverage_trace"] or [], dtype=float)
                if len(trace) >= 2:
                    curves.append(np.interp(grid, np.linspace(0.0, 1.0, len(trace)), trace))
            if not curves:
                continue
            stack = np.array(curves) * 100
            mean, std = stack.mean(axis=0), stack.std(axis=0)
            axes.plot(grid, mean, label=f"N = {robots} (mean of {len(curves)})")
            axes.fill_between(grid, mean - std, np.minimum(mean + std, 100.0), alpha=0.2)
        axes.plot([], [], " ", label="band: ± 1 std over seeds")
        axes.set_title(map_label(scenario), fontsize=9)
        axes.set_xlabel("normalised time (iteration / the run's last iteration)")
        axes.set_ylabel("area explored\n[% of the reachable free area]", fontsize=8)
        axes.set_ylim(0, 100)
        axes.grid(alpha=0.3)
        axes.legend(fontsize=7, loc="lower right")  # the curves rise from lower left to upper right
    figure.tight_layout()
    save(figure, path, fmt)


def _coverage_at_end(rows: list[dict[str, Any]]) -> Stat | None:
    """Coverage [%] when the runs ended; "censored" counts the runs that stopped short of their target."""
    if not rows:
        return None
    values = [100.0 * row["coverage_final"] for row in rows]
    short = sum(row.get("termination") != "coverage target reached" for row in rows)
    return Stat(statistics.fmean(values), statistics.pstdev(values) if len(values) > 1 else 0.0, len(values),
                short, 100.0)  # fmt: skip


def _population_coverage(rows: list[dict[str, Any]], path: Path, fmt: str) -> None:
    chosen = [row for row in rows if row["planner"] == "population"]
    maps = _maps(chosen)
    caps = sorted({int(row["max_iterations"]) for row in chosen if row.get("max_iterations")})
    cap = f"at most {caps[-1]} iterations" if caps else "its iteration limit"
    figure, (panels,) = _panels(len(maps), f"population: coverage when the run ended ({cap});\nthe paper's Fig. 8 "
                                "counts iterations to 80 %, which these runs seldom reach")  # fmt: skip
    if not maps:
        _empty(panels[0], "population")
    handles: list[Any] = []
    for axes, scenario in zip(panels, maps, strict=False):
        groups = group_by([r for r in chosen if r["scenario"] == scenario], "rc")
        drawn_robots = []
        for shift, ((rc,), group) in zip(offsets(len(groups)), groups.items(), strict=True):
            robots, stats = _by_robots(group, _coverage_at_end)
            handles.append(_points(axes, robots, stats, shift, f"R_c = {rc:g} map units"))
            drawn_robots += robots.tolist()
        axes.axhline(80.0, color="0.4", ls="--", lw=0.8)
        integer_ticks(axes, drawn_robots)
        axes.set_ylim(0, 100)
        axes.set_title(map_label(scenario), fontsize=9)
        axes.set_xlabel("robots N (points of one N are shifted apart)", fontsize=8)
        axes.set_ylabel("coverage at the end\n[% of the reachable free area]", fontsize=8)
        axes.grid(alpha=0.3)
    figure_legend(figure, handles, COVERAGE_HANDLES)
    save(figure, path, fmt)


COVERAGE_HANDLES = (
    Line2D([], [], marker="o", color="0.3", linestyle="none", label="filled: every run reached its target"),
    Line2D([], [], marker="o", color="0.3", mfc="white", linestyle="none",
           label="open: some runs ended short of it (at the cap)"),  # fmt: skip
    Line2D([], [], marker="|", color="0.3", linestyle="none", markersize=10, label="bars: ± 1 std over seeds"),
    Line2D([], [], color="0.4", ls="--", lw=0.8, label="80 %: the paper's Fig. 8 level"),
)
PLANNER_COLOURS = {"pack": "tab:blue", "population": "tab:orange"}
RC_STYLES = ("-", "--", ":", "-.")


def _pack_vs_population(rows: list[dict[str, Any]], path: Path, fmt: str) -> None:
    chosen = [r for r in rows if r["planner"] in PLANNER_COLOURS and r["robots"] == FIG9_ROBOTS]
    maps = _maps(chosen)
    figure, (panels,) = _panels(len(maps), f"{FIG9_ROBOTS} robots: share of runs at 80 % coverage by each "
                                "iteration (paper Fig. 9)")  # fmt: skip
    if not maps:
        _empty(panels[0], f"pack/population N={FIG9_ROBOTS}")
    handles: list[Any] = []
    for axes, scenario in zip(panels, maps, strict=False):
        here = [r for r in chosen if r["scenario"] == scenario]
        rcs = sorted({r["rc"] for r in here})
        for planner, colour in PLANNER_COLOURS.items():
            for style, rc in zip(RC_STYLES * len(rcs), rcs, strict=False):
                group = [r for r in here if r["planner"] == planner and r["rc"] == rc]
                if not group:
                    continue
                times, share = reached_by([r.get(LEVEL_COLUMNS["0.8"]) for r in group],
                                          [r["iterations"] for r in group])  # fmt: skip
                axes.step(np.maximum(times, 1.0), 100 * share, where="post", color=colour, ls=style, lw=1.3,
                          label=f"{planner}, R_c = {rc:g} ({len(group)} run{'s' * (len(group) > 1)})")  # fmt: skip
                axes.plot(times[-1], 100 * share[-1], "|", color=colour, ms=9)
        axes.set_xscale("log")
        axes.set_xlim(10, 1.3 * max(r["iterations"] for r in here))
        axes.set_ylim(-3, 103)
        axes.set_title(map_label(scenario), fontsize=9)
        axes.set_xlabel("iteration [planning rounds, log scale]")
        axes.set_ylabel("runs at 80 % coverage [% of runs]", fontsize=8)
        axes.grid(alpha=0.3, which="both")
        handles = axes.get_lines()
    cut = Line2D([], [], marker="|", color="0.3", ls="none", ms=9, label="end of the longest run (beyond it: unknown)")
    figure_legend(figure, [h for h in handles if not h.get_label().startswith("_")] if maps else [], [cut])
    save(figure, path, fmt)


MISSING_HANDLES = (
    Line2D([], [], marker="o", color="0.3", linestyle="none", label="filled: every run has the value"),
    Line2D([], [], marker="o", color="0.3", mfc="white", linestyle="none",
           label="open: some runs lack it (T_90: they never reached 90 %)"),  # fmt: skip
    Line2D([], [], marker="|", color="0.3", linestyle="none", markersize=10, label="bars: ± 1 std over seeds"),
)
METRIC_PLANNERS = ("pack", "pack-paper", "frontier", "fixed-base")
"""The planners the metrics figure draws (the population baseline's runs seldom reach 90 %)."""
METRIC_PANELS = (
    ("t90_s", "T_90: simulated time\nto 90 % coverage [s]"),
    ("overlap_ratio", "overlap ratio [1]: per-robot cells\nsummed / team cells - 1"),
)


def _metric_stat(rows: list[dict[str, Any]], column: str) -> Stat | None:
    values = [float(row[column]) for row in rows if row.get(column) is not None]
    if not values:
        return None
    missing = len(rows) - len(values)  # T_90 is null for a run that never reached 90 %
    return Stat(statistics.fmean(values), statistics.pstdev(values) if len(values) > 1 else 0.0, len(rows), missing)


def _metrics(rows: list[dict[str, Any]], path: Path, fmt: str) -> None:
    chosen = [row for row in rows if row["planner"] in METRIC_PLANNERS]
    maps = _maps(chosen)
    if not any(row.get(column) is not None for row in chosen for column, _ in METRIC_PANELS):
        figure = plt.figure(figsize=(6.4, 1.6))
        figure.text(0.5, 0.5, f"no {' or '.join(c for c, _ in METRIC_PANELS)} in these {len(chosen)} rows:\n"
                    "they were written before sim/metrics.py existed; re-run the sweep to fill them",
                    ha="center", va="center", fontsize=9)  # fmt: skip
        save(figure, path, fmt)
        return
    figure, panels = _panels(len(maps), "the field's metrics (Explore-Bench; definitions in sim/metrics.py)",
                             rows=len(METRIC_PANELS))  # fmt: skip
    if not maps:
        _empty(panels[0][0], "pack")
    handles: list[Any] = []
    for line, (column, label) in zip(panels, METRIC_PANELS, strict=True):
        for axes, scenario in zip(line, maps, strict=False):
            here = [r for r in chosen if r["scenario"] == scenario]
            if all(row.get(column) is None for row in here):
                axes.text(0.5, 0.5, f"no {column} in these rows: they were written\nbefore the metric existed "
                          "(re-run the sweep to fill it)", ha="center", va="center", fontsize=8,
                          transform=axes.transAxes)  # fmt: skip
                axes.set_axis_off()
                continue
            groups = group_by(here, "planner", "rc")
            drawn_robots = []
            for shift, ((planner, rc), group) in zip(offsets(len(groups)), groups.items(), strict=True):
                robots, stats = _by_robots(group, partial(_metric_stat, column=column))
                handles.append(_points(axes, robots, stats, shift, f"{planner}, R_c = {rc:g} map units"))
                drawn_robots += robots.tolist()
            integer_ticks(axes, drawn_robots)
            axes.set_title(map_label(scenario), fontsize=9)
            axes.set_xlabel("robots N (points of one N are shifted apart)", fontsize=8)
            axes.set_ylabel(label, fontsize=8)
            axes.grid(alpha=0.3)
    figure_legend(figure, handles, MISSING_HANDLES)
    save(figure, path, fmt)


def base_speed_of(row: dict[str, Any]) -> float | None:
    """The ``[base] speed`` of a sweep row (its key's ``|base<v>`` part), or None."""
    tail = str(row.get("key") or "").rpartition("|base")
    return float(tail[2]) if tail[1] else None


def _base_speed_curves(rows: list[dict[str, Any]], path: Path, fmt: str) -> None:
    """Coverage over sim time per base speed: the mean of the runs' traces up to the first run's
    end (nothing drawn past a run's end); each run's end is marked, a cross when it lost the base."""
    chosen = [row for row in rows if base_speed_of(row) is not None]
    timed = [row for row in chosen if row.get("time_trace")]
    maps = _maps(chosen)
    figure, panels = _panels(len(maps), "pack with a moving base: coverage over time per base speed")
    for axes, scenario in zip(panels[0], maps, strict=False):
        group = [row for row in timed if row["scenario"] == scenario]
        untimed = sum(row["scenario"] == scenario for row in chosen) - len(group)
        robots = sorted({row["robots"] for row in group})
        for speed in sorted({base_speed_of(row) for row in group}):  # type: ignore[type-var]
            runs = [row for row in group if base_speed_of(row) == speed]
            grid = np.linspace(0.0, min(row["time_trace"][-1] for row in runs), 400)
            traces = [np.interp(grid, row["time_trace"], np.asarray(row["coverage_trace"], dtype=float) * 100)
                      for row in runs]  # fmt: skip
            (line,) = axes.plot(grid, np.mean(traces, axis=0), label=f"base {speed:g} map units/s")
            for row in runs:
                lost = str(row.get("termination") or "").startswith("the pack cannot keep up")
                axes.plot(row["time_trace"][-1], row["coverage_trace"][-1] * 100, "x" if lost else "o",
                          color=line.get_color(), markersize=5)  # fmt: skip
        note = f" ({untimed} rows without a time trace left out)" if untimed else ""
        axes.set_title(f"{map_label(scenario)}, N = {', '.join(map(str, robots))}{note}", fontsize=9)
        axes.set_xlabel("sim time [s] (o: the run's end, x: it could not keep up with the base)")
        axes.set_ylabel("area explored [%]")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    save(figure, path, fmt)


def draw_figures(rows: list[dict[str, Any]], out: Path, fmt: str = "png") -> list[Path]:
    """Write ``FIGURES`` (as ``fmt``: png, pdf or svg) and ``table.md`` into ``out`` from sweep ``rows``."""
    from sim.outputs import replacing, write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ok = _ok(rows)
    paths = [out / f"{name}.{fmt}" for name in FIGURES]
    drawings: tuple[Callable[[Path], None], ...] = (
        lambda path: _iterations_vs_robots(ok, "pack", "0.9", "pack: iterations to 90 % coverage (paper Fig. 5)",
                                           path, fmt),
        lambda path: _coverage_curves(ok, path, fmt),
        lambda path: _population_coverage(ok, path, fmt),
        lambda path: _pack_vs_population(ok, path, fmt),
        lambda path: _metrics(ok, path, fmt),
    )  # fmt: skip
    for path, draw in zip(paths, drawings, strict=True):
        with replacing(path) as temporary:  # each figure whole, or the previous one kept
            draw(temporary)
    if any(base_speed_of(row) is not None for row in ok):
        paths.append(out / f"base_speed.{fmt}")
        with replacing(paths[-1]) as temporary:
            _base_speed_curves(ok, temporary, fmt)
    table = out / "table.md"
    from packexplore.figures_table import markdown_table

    write_text(table, markdown_table(ok, len(rows) - len(ok)))
    return [*paths, table]
