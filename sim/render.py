"""Static pictures with matplotlib: the ground-truth map with the start positions."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from sim.setup import Setup  # noqa: E402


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
    figure.savefig(out, dpi=dpi)
    plt.close(figure)
