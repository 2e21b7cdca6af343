"""Connectivity of the pack under R_c, computed on any set of positions.

The pack is connected iff the largest edge of a Euclidean minimum spanning tree of
the robots is at most R_c; that edge is also the smallest range that would keep
the pack connected, so ``R_c - edge`` is the pack's link margin.

Both functions take the condensed pairwise distances (``scipy.spatial.distance.pdist``)
so that a caller checking every physics step computes them once.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import pdist

from planner.types import Edges, Points2D

COINCIDENT = 1e-12
"""Stand-in length for a zero distance: csgraph reads an explicit 0 as "no edge"."""


def pair_indices(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each entry of a condensed distance vector for ``count`` robots."""
    return np.triu_indices(count, k=1)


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
    graph = csr_matrix((np.maximum(distances, COINCIDENT), pair_indices(count)), shape=(count, count))
    return float(minimum_spanning_tree(graph).data.max())


def links(positions: Points2D, comm_range: float, distances: np.ndarray | None = None) -> Edges:
    """``(E, 2)`` index pairs ``i < j`` of robots within ``comm_range`` of each other."""
    count = len(positions)
    if count < 2:
        return np.zeros((0, 2), dtype=np.int64)
    distances = pdist(positions) if distances is None else distances
    rows, cols = pair_indices(count)
    linked = distances <= comm_range
    return np.column_stack([rows[linked], cols[linked]]).astype(np.int64)
