"""Static pictures with matplotlib: the ground-truth map with the start positions."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch

from core.comm import CommModel
from sim.record import RecordedRun
from sim.setup import Setup

BELIEF_COLOURS = ["#2b2b33", "#e8e6dc", "#1e1e1e", "#f07820"]
"""unknown, free, occupied, frontier: the recording's annotation classes."""


def render_map(setup: Setup, out: Path, dpi: int = 120) -> None:
    """Draw ``setup``'s obstacles, start positions and communication discs to ``out`` (PNG)."""
    world, starts = setup.world, setup.starts
    figure, axes = plt.subplots(figsize=(6, 6 * world.height / world.width))
    axes.set_xlim(0, world.width)
    axes.set_ylim(0, world.height)
    axes.set_aspect("equal")
    for polygon in world.obstacles:
        axes.add_patch(PolygonPatch(list(polygon.exterior.coords), closed=True, color="0.25"))
    comm_range = setup.scenario.comm.range
    for x, y in starts:
        axes.add_patch(Circle((x, y), comm_range, fill=False, lw=0.4, color="tab:blue", alpha=0.5))
    axes.plot(starts[:, 0], starts[:, 1], "o", ms=3, color="tab:red")
    source = setup.scenario.world.path or f"{setup.scenario.world.generator} map"
    axes.set_title(f"{setup.scenario.name}: {source}, {len(starts)} robots")
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi, format="png")
    plt.close(figure)


def render_run(run: RecordedRun, out: Path, comm_model: CommModel | None = None, dpi: int = 130) -> None:
    """Draw a recorded run: the final belief map, each robot's track, the final pack and the
    links ``comm_model`` finds between the robots at the end (none without a model)."""
    from matplotlib.colors import ListedColormap

    figure, axes = plt.subplots(figsize=(6.4, 6.4))
    if run.belief is not None:
        height, width = run.belief.shape
        axes.imshow(run.belief, cmap=ListedColormap(BELIEF_COLOURS), vmin=0, vmax=3, origin="lower",
                    extent=(0, width, 0, height), interpolation="nearest")  # fmt: skip
        axes.set_xlim(0, width)
        axes.set_ylim(0, height)
    for outline in run.obstacles:
        axes.plot(outline[:, 0], outline[:, 1], color="0.45", lw=0.6)
    if len(run.steps):
        colours = plt.cm.tab10(np.arange(run.positions.shape[1]) % 10)
        for robot in range(run.positions.shape[1]):
            track = run.positions[:, robot]
            axes.plot(track[:, 0], track[:, 1], lw=0.7, color=colours[robot], alpha=0.85)
        final = run.positions[-1]
        if comm_model is not None:
            for i, j in comm_model.links(final).tolist():
                axes.plot(*zip(final[i], final[j], strict=True), color="tab:cyan", lw=1.0)
        axes.scatter(final[:, 0], final[:, 1], s=14, c=colours, edgecolors="white", linewidths=0.6, zorder=3)
    axes.set_aspect("equal")
    axes.set_title(f"{len(run.steps)} physics steps: belief map, robot tracks, final pack and links", fontsize=9)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi, format="png")
    plt.close(figure)
