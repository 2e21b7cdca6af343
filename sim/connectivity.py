"""Connectivity of the pack under R_c, computed on any set of positions.

The pack is connected iff the largest edge of a Euclidean minimum spanning tree of
the robots is at most R_c; that edge is also the smallest range that would keep
the pack connected, so ``R_c - edge`` is the pack's link margin.

Both functions take the condensed pairwise distances (``scipy.spatial.distance.pdist``)
so that a caller checking every physics step computes them once. The monitor calls
:func:`bottleneck_edge` at every physics step, so it runs Prim's algorithm on the dense
distance matrix in plain Python lists (about 15 us for 14 robots); a scipy sparse
matrix and ``minimum_spanning_tree`` cost ten times that at this size.
"""

from __future__ import annotations

import numpy as np
from functools import lru_cache

from scipy.spatial.distance import pdist, squareform

from planner.types import Edges, Points2D

COINCIDENT = 1e-12
"""Smallest bottleneck reported for two or more robots (the value the earlier scipy
version gave for coincident robots, whose zero distance csgraph reads as "no edge")."""


@lru_cache(maxsize=64)
def pair_indices(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each entry of a condensed distance vector for ``count`` robots (read-only)."""
    rows, cols = np.triu_indices(count, k=1)
    rows.flags.writeable = cols.flags.writeable = False
    return rows, cols


def pair_distances(positions: Points2D) -> np.ndarray:
    """Condensed pairwise distances of ``(N, 2)`` positions, equal to ``pdist(positions)``.

    The same float operations as scipy's euclidean kernel (``sqrt(dx*dx + dy*dy)``),
    without its per-call array-API dispatch, which costs more than the arithmetic for 14 robots.
    """
    positions = np.asarray(positions, dtype=float)
    rows, cols = pair_indices(len(positions))
    dx = positions[rows, 0] - positions[cols, 0]
    dy = positions[rows, 1] - positions[cols, 1]
    return np.sqrt(dx * dx + dy * dy)


def bottleneck_edge(positions: Points2D, distances: np.ndarray | None = None) -> float:
    """Largest edge of the minimum spanning tree of ``(N, 2)`` positions (0 for one robot).

    Args:
        positions: robot centres [map units].
        distances: their condensed pairwise distances, if already computed.
    """
    count = len(positions)
    if count < 2:
        return 0.0
    distances = pdist(positions) if distances is None else distances
    rows = squareform(distances).tolist()
    # Prim from robot 0: ``best[k]`` is the shortest edge from the tree to ``remaining[k]``.
    remaining = list(range(1, count))
    best = rows[0][1:]
    bottleneck = 0.0
    while remaining:
        edge = min(best)
        index = best.index(edge)
        bottleneck = max(bottleneck, edge)
        row = rows[remaining.pop(index)]
        best.pop(index)
        best = [old if old < row[k] else row[k] for old, k in zip(best, remaining, strict=True)]
    return max(bottleneck, COINCIDENT)


def links(positions: Points2D, comm_range: float, distances: np.ndarray | None = None) -> Edges:
    """``(E, 2)`` index pairs ``i < j`` of robots within ``comm_range`` of each other."""
    count = len(positions)
    if count < 2:
        return np.zeros((0, 2), dtype=np.int64)
    distances = pdist(positions) if distances is None else distances
    rows, cols = pair_indices(count)
    linked = distances <= comm_range
    return np.column_stack([rows[linked], cols[linked]]).astype(np.int64)
