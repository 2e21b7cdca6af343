"""``packexplore figures RESULTS --out DIR``: the paper's figures from sweep rows.

Each point is the mean +- std over seeds (one map of the same kind per seed). A run
that never reached the coverage level is *censored*: it counts with its last
iteration (a lower bound), is drawn with an open marker, and the table writes the
mean as ``>= mean``.

=========== =================================================================
``fig5.png`` pack: iterations to 90 % coverage vs N, one line per R_c (paper Fig. 5)
``fig6.png`` pack, R_c 35: coverage vs normalised time, N = 2, 5, 7, 10, 14 (Fig. 6);
            normalised time = iteration / the run's last iteration
``fig8.png`` population: iterations to 80 % coverage vs N, per R_c (Fig. 8)
``fig9.png`` pack vs population, 5 robots, iterations to 80 % per R_c (Fig. 9)
``table.md`` the same numbers, and the frontier / fixed-base baselines
``base_speed.png`` only with rows of a ``base_speeds`` sweep (issue #16): coverage vs
            iteration, one line per base speed, per scenario
=========== =================================================================

One iteration is one planning round, the paper's "time step", for every planner.
"""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FIG6_ROBOTS = (2, 5, 7, 10, 14)
FIG6_RC = 35.0
FIG9_ROBOTS = 5
FIGURES = ("fig5.png", "fig6.png", "fig8.png", "fig9.png")
DPI = 90


@dataclass(frozen=True)
class Stat:
    """Iterations to a coverage level over seeds."""

    mean: float
    std: float
    runs: int
    censored: int

    def text(self) -> str:
        """``"123 ± 4"``, ``">= 123 ± 4 (2/5 cut)"`` when some runs never got there."""
        core = f"{self.mean:.0f} ± {self.std:.0f}"
        return f"≥ {core} ({self.censored}/{self.runs} cut)" if self.censored else core


def map_label(scenario: str) -> str:
    """``paper-sparse`` for ``paper-sparse`` and for ``.../paper-sparse.toml``."""
    return Path(scenario).stem if scenario.endswith(".toml") else scenario


def iterations_to(rows: Iterable[dict[str, Any]], level: str) -> Stat | None:
    """Mean +- std of the iterations to ``level`` over ``rows``; censored runs count their last iteration."""
    values, censored = [], 0
    for row in rows:
        reached = row.get(f"it_{level}")
        if reached is None:
            censored += 1
            reached = row["iterations"]
        values.append(float(reached))
    if not values:
        return None
    std = statistics.pstdev(values) if len(values) > 1 else 0.0
    return Stat(statistics.fmean(values), std, len(values), censored)


def _ok(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [row for row in rows if row["status"] == "ok"]


def _mean_count(values: list[int]) -> str:
    """A mean count, with a decimal when small (0.2 must not read as 0)."""
    mean = statistics.fmean(values)
    return f"{mean:.0f}" if mean == 0 or mean >= 10 else f"{mean:.1f}"


def _group(rows: Iterable[dict[str, Any]], *fields: str) -> dict[tuple[Any, ...], list[dict[str, Any]]]:
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[tuple(row[name] for name in fields)].append(row)
    return dict(sorted(groups.items()))


def _maps(rows: list[dict[str, Any]]) -> list[str]:
    return sorted({row["scenario"] for row in rows})


def _panels(count: int, title: str) -> tuple[Figure, list[Axes]]:
    figure, axes = plt.subplots(1, max(count, 1), figsize=(5.0 * max(count, 1), 3.8), squeeze=False)
    figure.suptitle(title, fontsize=10)
    return figure, list(axes[0])


def _empty(axes: Axes, what: str) -> None:
    axes.text(0.5, 0.5, f"no {what} rows", ha="center", va="center", transform=axes.transAxes)


def _iterations_vs_robots(rows: list[dict[str, Any]], planner: str, level: str, title: str, path: Path) -> None:
    chosen = [row for row in rows if row["planner"] == planner]
    maps = _maps(chosen)
    figure, panels = _panels(len(maps), title)
    if not maps:
        _empty(panels[0], planner)
    for axes, scenario in zip(panels, maps, strict=False):
        for (rc,), group in _group([r for r in chosen if r["scenario"] == scenario], "rc").items():
            # Every group holds rows, so each has a Stat.
            stats = {n: s for (n,), g in _group(group, "robots").items() if (s := iterations_to(g, level)) is not None}
            robots = np.array(sorted(stats))
            mean = np.array([stats[n].mean for n in robots])
            std = np.array([stats[n].std for n in robots])
            line = axes.errorbar(robots, mean, yerr=std, marker="o", capsize=3, label=f"R_c = {rc:g}")
            cut = np.array([stats[n].censored > 0 for n in robots])
            axes.plot(robots[cut], mean[cut], "o", mfc="white", color=line[0].get_color(), zorder=5)
        axes.set_title(map_label(scenario), fontsize=9)
        axes.set_xlabel("robots N")
        axes.set_ylabel(f"iterations to {float(level):.0%} coverage")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=DPI)
    plt.close(figure)


def _coverage_curves(rows: list[dict[str, Any]], path: Path) -> None:
    chosen = [r for r in rows if r["planner"] == "pack" and r["rc"] == FIG6_RC and r["robots"] in FIG6_ROBOTS]
    maps = _maps(chosen)
    figure, panels = _panels(len(maps), f"pack: coverage vs normalised time, R_c = {FIG6_RC:g} (paper Fig. 6)")
    if not maps:
        _empty(panels[0], "pack R_c 35")
    grid = np.linspace(0.0, 1.0, 101)
    for axes, scenario in zip(panels, maps, strict=False):
        for (robots,), group in _group([r for r in chosen if r["scenario"] == scenario], "robots").items():
            curves = []
            for row in group:
                trace = np.asarray(json.loads(row["coverage_trace"] or "[]"), dtype=float)
                if len(trace) >= 2:
                    curves.append(np.interp(grid, np.linspace(0.0, 1.0, len(trace)), trace))
            if not curves:
                continue
            stack = np.array(curves) * 100
            mean, std = stack.mean(axis=0), stack.std(axis=0)
            axes.plot(grid, mean, label=f"N = {robots}")
            axes.fill_between(grid, mean - std, mean + std, alpha=0.2)
        axes.set_title(map_label(scenario), fontsize=9)
        axes.set_xlabel("normalised time (iteration / last iteration)")
        axes.set_ylabel("area explored [%]")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=DPI)
    plt.close(figure)


def _pack_vs_population(rows: list[dict[str, Any]], path: Path) -> None:
    chosen = [r for r in rows if r["planner"] in ("pack", "population") and r["robots"] == FIG9_ROBOTS]
    maps = _maps(chosen)
    figure, panels = _panels(len(maps), f"{FIG9_ROBOTS} robots: iterations to 80 % coverage (paper Fig. 9)")
    if not maps:
        _empty(panels[0], f"pack/population N={FIG9_ROBOTS}")
    for axes, scenario in zip(panels, maps, strict=False):
        here = [r for r in chosen if r["scenario"] == scenario]
        rcs = sorted({r["rc"] for r in here})
        for offset, planner in ((-0.2, "pack"), (0.2, "population")):
            stats = [iterations_to([r for r in here if r["planner"] == planner and r["rc"] == rc], "0.8") for rc in rcs]
            x = np.arange(len(rcs)) + offset
            heights = [s.mean if s else 0.0 for s in stats]
            bars = axes.bar(x, heights, width=0.4, yerr=[s.std if s else 0.0 for s in stats], capsize=3,
                            label=planner, hatch=None)  # fmt: skip
            for bar, stat in zip(bars, stats, strict=True):
                if stat and stat.censored:
                    bar.set_hatch("//")
                    axes.annotate("≥", (bar.get_x() + bar.get_width() / 2, bar.get_height()), ha="center", va="bottom")
        axes.set_xticks(np.arange(len(rcs)), [f"R_c = {rc:g}" for rc in rcs])
        axes.set_yscale("log")
        axes.set_title(f"{map_label(scenario)} (hatched: some runs cut before 80 %)", fontsize=9)
        axes.set_ylabel("iterations to 80 % coverage")
        axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=DPI)
    plt.close(figure)


def _table(rows: list[dict[str, Any]], errors: int) -> str:
    lines = ["# Results", "", "Mean ± std over seeds; `≥` marks levels some runs never reached "
             "(they count with their last iteration). One iteration = one planning round.", ""]  # fmt: skip
    for planner, level, title in (("pack", "0.9", "Fig. 5: pack, iterations to 90 %"),
                                  ("population", "0.8", "Fig. 8: population, iterations to 80 %"),
                                  ("pack", "0.8", "Fig. 9: pack, iterations to 80 %")):  # fmt: skip
        chosen = [r for r in rows if r["planner"] == planner]
        if not chosen:
            continue
        rcs = sorted({r["rc"] for r in chosen})
        lines += [f"## {title}", "", "| map | N | " + " | ".join(f"R_c {rc:g}" for rc in rcs) + " |",
                  "|---|---|" + "---|" * len(rcs)]  # fmt: skip
        for (scenario, robots), group in _group(chosen, "scenario", "robots").items():
            cells = [iterations_to([r for r in group if r["rc"] == rc], level) for rc in rcs]
            texts = " | ".join(c.text() if c else "-" for c in cells)
            lines.append(f"| {map_label(scenario)} | {robots} | {texts} |")
        lines.append("")
    lines += ["## All planners", "",
              "| planner | map | N | R_c | runs | coverage at end | it to 80 % | it to 90 % | disconnected steps "
              "| runs disconnected | stalls | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (planner, scenario, robots, rc), group in _group(rows, "planner", "scenario", "robots", "rc").items():
        coverage = [r["coverage_final"] for r in group]
        violations = [r["connectivity_violations"] for r in group]
        stalls = [r["stalls"] for r in group if r["stalls"] is not None]
        eighty, ninety = iterations_to(group, "0.8"), iterations_to(group, "0.9")
        stall_text = f"{statistics.fmean(stalls):.0f}" if stalls else "-"
        lines.append(
            f"| {planner} | {map_label(scenario)} | {robots} | {rc:g} | {len(group)} "
            f"| {statistics.fmean(coverage):.3f} ± {statistics.pstdev(coverage):.3f} "
            f"| {eighty.text() if eighty else '-'} | {ninety.text() if ninety else '-'} "
            f"| {_mean_count(violations)} | {sum(v > 0 for v in violations)}/{len(group)} "
            f"| {stall_text} | {statistics.fmean(r['wall_s'] for r in group):.0f} |"
        )
    lines += ["", f"{len(rows)} runs ok, {errors} failed (rows with status `error` are left out)."]
    return "\n".join(lines) + "\n"


def base_speed_of(row: dict[str, Any]) -> float | None:
    """The ``[base] speed`` of a sweep row (its key's ``|base<v>`` part), or None."""
    tail = str(row.get("key") or "").rpartition("|base")
    return float(tail[2]) if tail[1] else None


def _base_speed_curves(rows: list[dict[str, Any]], path: Path) -> None:
    chosen = [row for row in rows if base_speed_of(row) is not None]
    maps = _maps(chosen)
    figure, panels = _panels(len(maps), "pack with a moving base: coverage per base speed")
    for axes, scenario in zip(panels, maps, strict=False):
        group = [row for row in chosen if row["scenario"] == scenario]
        for speed in sorted({base_speed_of(row) for row in group}):  # type: ignore[type-var]
            traces = [np.asarray(json.loads(row["coverage_trace"] or "[]"), dtype=float) * 100
                      for row in group if base_speed_of(row) == speed]  # fmt: skip
            longest = max(len(trace) for trace in traces)
            padded = np.array([np.pad(trace, (0, longest - len(trace)), mode="edge") for trace in traces])
            robots = sorted({row["robots"] for row in group})
            axes.plot(np.arange(longest), padded.mean(axis=0), label=f"base {speed:g} map units/s")
        axes.set_title(f"{map_label(scenario)}, N = {', '.join(map(str, robots))}", fontsize=9)
        axes.set_xlabel("iteration (the paper's time step)")
        axes.set_ylabel("area explored [%]")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=DPI)
    plt.close(figure)


def draw_figures(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """Write ``FIGURES`` and ``table.md`` into ``out`` from sweep ``rows``; return the paths."""
    from sim.outputs import replacing, write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ok = _ok(rows)
    paths = [out / name for name in FIGURES]
    drawings: tuple[Callable[[Path], None], ...] = (
        lambda path: _iterations_vs_robots(ok, "pack", "0.9", "pack: iterations to 90 % coverage (paper Fig. 5)", path),
        lambda path: _coverage_curves(ok, path),
        lambda path: _iterations_vs_robots(ok, "population", "0.8",
                                           "population: iterations to 80 % coverage (paper Fig. 8)", path),
        lambda path: _pack_vs_population(ok, path),
    )  # fmt: skip
    for path, draw in zip(paths, drawings, strict=True):
        with replacing(path) as temporary:  # each figure whole, or the previous one kept
            draw(temporary)
    if any(base_speed_of(row) is not None for row in ok):
        paths.append(out / "base_speed.png")
        with replacing(paths[-1]) as temporary:
            _base_speed_curves(ok, temporary)
    table = out / "table.md"
    write_text(table, _table(ok, len(rows) - len(ok)))
    return [*paths, table]
