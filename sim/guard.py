"""The bounds of one move and the execution guard's obstacle check (``sim/tracking.py``).

The run loop hands the trajectory stage the transit range and the separation of each
move (:func:`move_transit_range`, :func:`move_min_separation`) and, while it tracks the
move, asks :func:`blocked_robot` whether a scan on the way shows a path running into an
obstacle.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import pdist

from core.grid import cells_of
from core.types import Points2D
from planner.belief import OCCUPIED, BeliefMap
from planner.interface import PackPlan
from planner.spec import Ranges

TRACKING_SPEED_FRACTION = 0.95
"""Trajectories are timed for this fraction of ``max_speed``: the tracker keeps speed in hand."""

LOOKAHEAD_STEPS = 12
"""How many physics steps of the upcoming trajectory the obstacle guard checks (0.6 s,
about 6 map units at full speed): far enough to stop before contact, near enough that
a robot keeps going toward an obstacle it will only reach later in the move."""

def blocked_robot(ahead: np.ndarray, footprint: Points2D, belief: BeliefMap) -> int | None:
    """The first robot whose ``(K, N, 2)`` upcoming positions, each grown by the ``(F, 2)``
    ``footprint``, run into a known obstacle of ``belief``; None if none does."""
    if len(ahead) == 0 or ahead.shape[1] == 0:
        return None
    cells = belief.cells
    # Only a robot with an OCCUPIED cell in the box its grown points span can be blocked. The
    # box's corners are grown points themselves (rounding is monotone: min(a) + min(f) is the
    # least a + f), and cells_of is monotone, so the box holds every cell the full test reads.
    low_rows, low_cols = cells_of(ahead.min(axis=0) + footprint.min(axis=0), cells.shape)
    high_rows, high_cols = cells_of(ahead.max(axis=0) + footprint.max(axis=0), cells.shape)
    boxes = zip(low_rows.tolist(), low_cols.tolist(), high_rows.tolist(), high_cols.tolist(), strict=True)
    near = [robot for robot, (r0, c0, r1, c1) in enumerate(boxes)
            if (cells[r0 : r1 + 1, c0 : c1 + 1] == OCCUPIED).any()]  # fmt: skip
    if not near:
        return None
    points = ahead[:, near, None, :] + footprint[None, None, :, :]  # (K, n, F, 2)
    rows, cols = cells_of(points, cells.shape)
    hit = (cells[rows, cols] == OCCUPIED).any(axis=(0, 2))
    return near[int(np.argmax(hit))] if hit.any() else None


def move_transit_range(plan: PackPlan, positions: Points2D, ranges: Ranges) -> float:
    """The range trajopt must hold every tree link within during this move.

    The transit range (``sim/loop.py``'s module docstring), or the longest tree link at
    the start if the pack already stands further apart (then motion toward the
    targets may not stretch it further).
    """
    edges = np.asarray(plan.tree_edges, dtype=np.int64).reshape(-1, 2)
    at_start = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1).max(initial=0.0)
    return max(ranges.transit_range, float(plan.link_range), float(at_start) + 1e-6)


def move_min_separation(
    positions: Points2D, ranges: Ranges, plan: PackPlan | None = None, radius: float = 0.0
) -> float:
    """The separation trajopt must keep: ``Ranges.min_separation``, or less if the
    robots already stand closer (tracking error); a motion cannot undo that instantly.

    Or less if ``plan`` walks the pack back to a configuration it stood in with a pair closer
    (``PackPlan.min_separation``, set only by the liveness fallback's walk back to a recorded
    start, ``planner/rewind.py``), but never below ``2 * radius``. Without it the stage refused
    such a step at once ("targets too close": a pair recorded 4.95 apart, spacing 5), cut it where
    the pair reached the spacing, and the fallback idled on it again and again (a map_saver office,
    N 6, R_c 25: coverage flat for 250 iterations). What it keeps: the stage holds every pair at
    least this far apart at every instant by its own rule (the targets' test, the NLP's constraint,
    the check, the prefix cut), so no two robots come closer than the pack already stood, and,
    with the floor, no two footprints of ``radius`` overlap (a request below it is not granted:
    the step is refused as before). The bound is one number for every pair, as the rule for
    robots that stand closer already is."""
    spacing = ranges.min_separation
    if plan is not None and plan.min_separation is not None:
        spacing = min(spacing, max(plan.min_separation - 1e-6, 2.0 * radius))
    if len(positions) < 2:
        return spacing
    closest = float(pdist(positions).min())
    return min(spacing, closest - 1e-6)
