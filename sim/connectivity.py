"""Connectivity of the pack under R_c, computed on any set of positions.

The pack is connected iff the largest edge of a Euclidean minimum spanning tree of
the robots is at most R_c; that edge is also the smallest range that would keep
the pack connected, so ``R_c - edge`` is the pack's link margin.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from planner.types import Edges, Points2D

COINCIDENT = 1e-12
"""Stand-in length for a zero distance: csgraph reads an explicit 0 as "no edge"."""


def bottleneck_edge(positions: Points2D) -> float:
    """Largest edge of the minimum spanning tree of ``(N, 2)`` positions (0 for one robot)."""
    if len(positions) < 2:
        return 0.0
    distances = squareform(np.maximum(pdist(positions), COINCIDENT))
    tree = minimum_spanning_tree(distances)
    return float(tree.data.max())


def links(positions: Points2D, comm_range: float) -> Edges:
    """``(E, 2)`` index pairs ``i < j`` of robots within ``comm_range`` of each other."""
    if len(positions) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    distances = squareform(pdist(positions))
    rows, cols = np.nonzero(np.triu(distances <= comm_range, k=1))
    return np.column_stack([rows, cols]).astype(np.int64)
