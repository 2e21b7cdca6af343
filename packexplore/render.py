"""Static pictures with matplotlib: the ground-truth map with the starts, and a recorded run.

Both are 300 dpi, in the format of the output's suffix (``.png``, ``.pdf`` or ``.svg``),
with axes in map units, a title naming the scenario, N, R_c and R_s, and a legend for
every colour and marker.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from matplotlib.patches import Polygon as PolygonPatch

from core.comm import CommModel
from packexplore.chart import save
from sim.recording_io import RecordedRun
from sim.setup import Setup

BELIEF_COLOURS = ["#6e6e7a", "#e8e6dc", "#111111", "#f07820"]
"""unknown, free, occupied, frontier: the recording's annotation classes."""
BELIEF_CLASSES = ("unknown", "free", "occupied", "frontier")
PICTURE_SUFFIXES = (".png", ".pdf", ".svg")


def _format(out: Path) -> str:
    return out.suffix.lower().lstrip(".") or "png"


def _axes_in_map_units(axes: Any, width: float, height: float) -> None:
    axes.set_xlim(0, width)
    axes.set_ylim(0, height)
    axes.set_aspect("equal")
    axes.set_xlabel("x [map units = grid cells]", fontsize=8)
    axes.set_ylabel("y [map units]", fontsize=8)


def render_map(setup: Setup, out: Path, fmt: str | None = None) -> None:
    """Draw ``setup``'s obstacles, start positions and communication discs to ``out``."""
    world, starts, scenario = setup.world, setup.starts, setup.scenario
    figure, axes = plt.subplots(figsize=(7.2, 6 * world.height / world.width))
    _axes_in_map_units(axes, world.width, world.height)
    for polygon in world.obstacles:
        axes.add_patch(PolygonPatch(list(polygon.exterior.coords), closed=True, color="0.25"))
    comm_range = scenario.comm.range
    for x, y in starts:
        axes.add_patch(Circle((x, y), comm_range, fill=False, lw=0.4, color="tab:blue", alpha=0.5))
    axes.plot(starts[:, 0], starts[:, 1], "o", ms=3, color="tab:red")
    source = scenario.world.path or f"{scenario.world.generator} map"
    axes.set_title(f"{scenario.name} ({source}): N = {len(starts)}, R_c = {comm_range:g}, "
                   f"R_s = {scenario.sensing.range:g} map units", fontsize=9)  # fmt: skip
    handles = [
        Patch(color="0.25", label="obstacle (ground truth)"),
        Line2D([], [], marker="o", ms=3, color="tab:red", ls="none", label="start position of a robot"),
        Line2D([], [], marker="o", ms=9, mfc="none", color="tab:blue", ls="none",
               label=f"comm range R_c = {comm_range:g} around each start"),  # fmt: skip
    ]
    axes.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    save(figure, out, fmt or _format(out))


def _title(run: RecordedRun) -> str:
    """Scenario, N, R_c, R_s and the coverage reached, from the recording's resolved scenario."""
    try:
        config = tomllib.loads(run.config_toml)
    except tomllib.TOMLDecodeError:
        config = {}

    def value(table: str, key: str) -> Any:
        section = config.get(table)
        return section.get(key) if isinstance(section, dict) else None

    robots = run.positions.shape[1] if run.positions.ndim == 3 else value("pack", "count")
    parts = [f"N = {robots}"]
    for name, table, key in (("R_c", "comm", "range"), ("R_s", "sensing", "range")):
        number = value(table, key)
        if isinstance(number, int | float):
            parts.append(f"{name} = {number:g}")
    coverage = "" if run.coverage is None else f"\ncoverage {run.coverage:.1%} at iteration {run.iterations}, "
    return (f"{config.get('name', 'run')}: {', '.join(parts)} map units{coverage}"
            f"{'' if coverage else ', '}{len(run.steps)} physics steps")  # fmt: skip


def render_run(run: RecordedRun, out: Path, comm_model: CommModel | None = None, fmt: str | None = None) -> None:
    """Draw a recorded run: the final belief map, each robot's track from its start (a square),
    the final pack (dots) and the links ``comm_model`` finds between the robots at the end."""
    from matplotlib.colors import ListedColormap

    figure, axes = plt.subplots(figsize=(8.6, 6.4))
    if run.belief is not None:
        height, width = run.belief.shape
        axes.imshow(run.belief, cmap=ListedColormap(BELIEF_COLOURS), vmin=0, vmax=3, origin="lower",
                    extent=(0, width, 0, height), interpolation="nearest")  # fmt: skip
        _axes_in_map_units(axes, width, height)
    else:
        axes.set_aspect("equal")
    for outline in run.obstacles:
        axes.plot(outline[:, 0], outline[:, 1], color="0.45", lw=0.6)
    handles: list[Any] = [Patch(color=colour, label=f"belief: {name}")
                          for colour, name in zip(BELIEF_COLOURS, BELIEF_CLASSES, strict=True)]  # fmt: skip
    handles.append(Line2D([], [], color="0.45", lw=0.6, label="obstacle outline (ground truth)"))
    if len(run.steps):
        robots = run.positions.shape[1]
        colours = plt.cm.tab20(np.arange(robots) % 20)
        for robot in range(robots):
            track = run.positions[:, robot]
            axes.plot(track[:, 0], track[:, 1], lw=0.7, color=colours[robot], alpha=0.85)
        start, final = run.positions[0], run.positions[-1]
        if comm_model is not None:
            for i, j in comm_model.links(final).tolist():
                axes.plot(*zip(final[i], final[j], strict=True), color="tab:cyan", lw=1.0)
            handles.append(Line2D([], [], color="tab:cyan", lw=1.0, label="link at the end (comm model)"))
        axes.scatter(start[:, 0], start[:, 1], s=16, marker="s", c=colours, edgecolors="black", linewidths=0.5,
                     zorder=3)  # fmt: skip
        axes.scatter(final[:, 0], final[:, 1], s=14, c=colours, edgecolors="white", linewidths=0.6, zorder=3)
        handles += [
            Line2D([], [], marker="s", ms=5, color="0.6", mec="black", ls="none", label="start"),
            Line2D([], [], marker="o", ms=5, color="0.6", mec="white", ls="none", label="position at the end"),
        ]
        handles += [Line2D([], [], color=colours[robot], lw=1.5, label=f"r{robot}: track") for robot in range(robots)]
    axes.set_title(_title(run), fontsize=9)
    axes.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False,
                ncol=1 if len(handles) <= 24 else 2)  # fmt: skip
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    save(figure, out, fmt or _format(out))
