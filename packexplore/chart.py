"""What every figure shares: formats and resolution, offsets, integer ticks, censoring, saving.

A run that never reached a coverage level is *censored* at its last iteration: its true
count is larger than that. The figures never draw such a count as if it were measured:
a group of runs with censored members is an open marker, its spread is cut at the cap
(:func:`capped_spread`), and a baseline whose runs are mostly censored is drawn as the
fraction of runs that reached the level by each iteration (:func:`reached_by`, the
Kaplan-Meier estimate), which treats a censored run as "not yet" until it was cut.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FORMATS = ("png", "pdf", "svg")
DPI = 300
METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": None},
    "pdf": {"Creator": None, "Producer": None, "CreationDate": None},
    "svg": {"Creator": None, "Date": None},
}
"""No timestamps or versions in the files, so the same rows give the same bytes."""


def save(figure: Figure, path: Path, fmt: str) -> None:
    """Write ``figure`` to ``path`` as ``fmt`` at :data:`DPI`, cropped to what is drawn (legends outside
    the axes included), and close it."""
    with plt.rc_context({"svg.hashsalt": "packexplore"}):  # SVG element ids from a fixed salt, not a random one
        figure.savefig(path, dpi=DPI, format=fmt, metadata=METADATA[fmt], bbox_inches="tight", pad_inches=0.08)
    plt.close(figure)


def offsets(count: int, spread: float = 0.36) -> np.ndarray:
    """``(count,)`` x shifts centred on 0, ``spread`` wide in all, so error bars of a group sit side by side."""
    if count <= 1:
        return np.zeros(max(count, 0))
    return np.linspace(-spread / 2, spread / 2, count)


def integer_ticks(axes: Axes, values: Sequence[int]) -> None:
    """Ticks exactly at the N values drawn (N is a count: never 3.5)."""
    ticks = sorted(set(values))
    axes.set_xticks(ticks, [str(value) for value in ticks])
    axes.set_xlim(min(ticks) - 0.7, max(ticks) + 0.7)


def capped_spread(mean: np.ndarray, std: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """``(2, K)`` lower and upper error-bar lengths, the upper cut so that no bar runs above ``cap``."""
    upper = np.clip(np.minimum(mean + std, cap) - mean, 0.0, None)
    return np.vstack([std, upper])


def reached_by(reached: Sequence[int | None], last: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """The fraction of runs that reached a level by each iteration (Kaplan-Meier, right-censored).

    Args:
        reached: per run, the first iteration at the level, or None if it never got there.
        last: per run, its last iteration (where a run that never got there was cut).

    Returns:
        ``(iterations, fraction)``: a step function starting at ``(0, 0)``, with a step at each
        iteration where a run reached the level, and ending at the last censoring time.
    """
    events = sorted((r if r is not None else t, r is not None) for r, t in zip(reached, last, strict=True))
    at_risk = len(events)
    surviving = 1.0
    times, fraction = [0.0], [0.0]
    index = 0
    while index < len(events):
        time = events[index][0]
        hits = cuts = 0
        while index < len(events) and events[index][0] == time:
            hits += events[index][1]
            cuts += not events[index][1]
            index += 1
        if hits:
            surviving *= 1.0 - hits / at_risk
            times.append(float(time))
            fraction.append(1.0 - surviving)
        at_risk -= hits + cuts
    end = float(max(last)) if len(last) else 0.0
    if times[-1] < end:
        times.append(end)
        fraction.append(fraction[-1])
    return np.asarray(times), np.asarray(fraction)


MARKER_HANDLES = (
    Line2D([], [], marker="o", color="0.3", linestyle="none", label="filled: every run reached the level"),
    Line2D([], [], marker="o", color="0.3", mfc="white", linestyle="none",
           label="open: some runs were cut first (a lower bound)"),  # fmt: skip
    Line2D([], [], marker="|", color="0.3", linestyle="none", markersize=10,
           label="bars: ± 1 std over seeds, cut at the iteration cap"),  # fmt: skip
)
"""What the markers and bars of a mean +- std plot mean."""


def figure_legend(figure: Figure, handles: Sequence[Any], extra: Sequence[Any] = MARKER_HANDLES,
                  columns: int = 3) -> None:  # fmt: skip
    """One legend below every panel: the lines (by label, once each) and then ``extra``.

    Below the panels, it never covers a point; ``tight_layout`` is given the room.
    """
    unique = list({handle.get_label(): handle for handle in handles}.values())
    entries = [*unique, *extra]
    rows = -(-len(entries) // columns)
    figure.legend(handles=entries, loc="lower center", ncol=columns, fontsize=7, frameon=False)
    height = figure.get_size_inches()[1]
    figure.tight_layout(rect=(0.0, min(0.4, (0.16 + 0.17 * rows) / height), 1.0, 1.0))
