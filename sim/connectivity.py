"""Connectivity of the pack under a comm model, computed on any set of positions.

The pack is connected iff the largest edge of a minimum spanning tree of the robots'
link costs (``core.comm``; for the disc, their distances) is linked; that edge is also
the smallest R_c that would keep a disc-linked pack connected, so the model's
``margin_of(edge)`` (the disc: ``R_c - edge``) is the pack's link margin.

Both functions take condensed pairwise costs (``scipy.spatial.distance.pdist`` order,
the disc's are the distances) so that a caller checking every physics step computes
them once. The monitor runs :class:`BottleneckTracker` at every physics step; its
Prim's algorithm works on the dense cost matrix in plain Python lists (about 15 us for 14 robots); a scipy sparse
matrix and ``minimum_spanning_tree`` cost ten times that at this size.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import pdist, squareform

from core.comm import pair_distances, pair_indices
from core.types import Points2D

COINCIDENT = 1e-12
"""Smallest bottleneck reported for two or more robots (the value the earlier scipy
version gave for coincident robots, whose zero distance csgraph reads as "no edge")."""


def bottleneck_edge(positions: Points2D, distances: np.ndarray | None = None) -> float:
    """Largest edge of the minimum spanning tree of ``(N, 2)`` positions (0 for one robot).

    Args:
        positions: robot centres [map units].
        distances: their condensed pairwise link costs (the disc's: distances), if
            already computed; None for the distances.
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


class BottleneckTracker:
    """:func:`bottleneck_edge` for a pack that moves a little between calls (one per physics step).

    A spanning tree is minimum iff every edge outside it is at least as long as the
    longest tree edge on the path that edge closes (the cycle property). After a small
    move the last minimum spanning tree usually passes that test, a few numpy operations
    on the ``(pairs - N + 1, N - 1)`` path incidence of the tree; only when it fails is
    Prim run again. Every minimum spanning tree has the same largest edge, so the result
    equals :func:`bottleneck_edge`'s float for float.
    """

    def __init__(self) -> None:
        self._count = -1
        self._tree = np.zeros(0, dtype=np.intp)  # condensed indices of the tree's edges
        self._others = np.zeros(0, dtype=np.intp)  # condensed indices of every other pair
        self._paths = np.zeros((0, 0))  # 1.0 where a tree edge lies on the path an other pair closes

    def __call__(self, positions: Points2D, distances: np.ndarray | None = None) -> float:
        """The largest minimum-spanning-tree edge of ``(N, 2)`` positions (0 for one robot)."""
        count = len(positions)
        if count < 2:
            return 0.0
        distances = pair_distances(positions) if distances is None else distances
        if count == self._count:
            lengths = distances[self._tree]
            if (distances[self._others] >= (self._paths * lengths).max(axis=1, initial=0.0)).all():
                return max(float(lengths.max()), COINCIDENT)
        return self._rebuild(distances, count)

    def _rebuild(self, distances: np.ndarray, count: int) -> float:
        rows = squareform(distances).tolist()
        # Prim from robot 0, remembering which tree node each remaining robot's best edge comes from.
        remaining, best, source = list(range(1, count)), rows[0][1:], [0] * (count - 1)
        order, parent = [], [0] * count
        while remaining:
            index = best.index(min(best))
            node = remaining.pop(index)
            best.pop(index)
            parent[node] = source.pop(index)
            order.append(node)
            row = rows[node]
            closer = [row[k] < old for old, k in zip(best, remaining, strict=True)]
            best = [row[k] if near else old for old, k, near in zip(best, remaining, closer, strict=True)]
            source = [node if near else old for old, near in zip(source, closer, strict=True)]
        # on_path[v, e]: tree edge e (the edge into order[e]) lies on the path from v to robot 0.
        on_path = np.zeros((count, count - 1), dtype=bool)
        for edge, node in enumerate(order):
            on_path[node] = on_path[parent[node]]
            on_path[node, edge] = True
        low = np.minimum(order, [parent[node] for node in order])
        high = np.maximum(order, [parent[node] for node in order])
        self._tree = count * low - low * (low + 1) // 2 + high - low - 1
        first, second = pair_indices(count)
        others = np.ones(len(first), dtype=bool)
        others[self._tree] = False
        self._others = np.flatnonzero(others)
        self._paths = (on_path[first[self._others]] ^ on_path[second[self._others]]).astype(float)
        self._count = count
        return max(float(distances[self._tree].max()), COINCIDENT)
