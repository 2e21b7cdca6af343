"""The connection graph (paper section II-B) and the spanning tree the DFS walks.

Two robots are connected when the comm model links them (``core.comm``; the paper's
disc: when they are at most R_c apart). The DFS of Algorithm 2
walks this graph from the start robot; the tree it leaves behind (parent -> child)
is the set of links the plan keeps.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, depth_first_order, minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from core.comm import CommModel
from core.types import Edges, Points2D


def connection_graph(positions: Points2D, model: CommModel, max_distance: float | None = None) -> csr_matrix:
    """``(N, N)`` sparse graph with an edge, weighted by its length, wherever ``model`` links two
    robots (and they are at most ``max_distance`` apart, when given)."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    distances = pdist(positions)
    linked = np.asarray(model.margin_of(model.pair_costs(positions, distances))) >= 0.0
    if max_distance is not None:
        linked &= distances <= max_distance
    # A zero-length link would vanish from a sparse matrix; keep it with a tiny weight.
    return csr_matrix(squareform(np.where(linked, np.maximum(distances, 1e-12), 0.0)))


def is_connected(positions: Points2D, model: CommModel, max_distance: float | None = None) -> bool:
    """True when the connection graph of ``model`` (links at most ``max_distance`` long) is one component."""
    if len(positions) <= 1:
        return True
    count, _ = connected_components(connection_graph(positions, model, max_distance), directed=False)
    return bool(count == 1)


def spanning_tree(
    positions: Points2D, root: int, link_range: float, model: CommModel
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Depth-first order and parents of a spanning tree of the pack, from ``root``.

    The DFS walks the graph of the model's links <= ``link_range`` long when that graph is
    connected (then every tree link is within the plan's link range already at the start),
    else the whole connection graph of ``model``. A pack that is split even so is
    bridged by the shortest links of its Euclidean minimum spanning tree, so the tree
    always spans every robot and a stray robot is pulled back into the pack.

    Returns:
        ``(N,)`` robots in DFS order (``root`` first) and ``(N,)`` each robot's parent
        (-1 for the root).
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    count = len(positions)
    if count == 1:
        return np.array([root], dtype=np.intp), np.array([-1], dtype=np.intp)
    graph = connection_graph(positions, model, link_range)
    if connected_components(graph, directed=False)[0] > 1:
        graph = connection_graph(positions, model)
    if connected_components(graph, directed=False)[0] > 1:
        distances = np.maximum(squareform(pdist(positions)), 1e-12)
        np.fill_diagonal(distances, 0.0)
        bridges = minimum_spanning_tree(csr_matrix(distances))
        graph = graph.maximum(bridges).maximum(bridges.T)
    order, parent = depth_first_order(graph, root, directed=False, return_predecessors=True)
    parent = parent.astype(np.intp)
    parent[parent < 0] = -1
    return order.astype(np.intp), parent


def tree_edges(order: npt.NDArray[np.intp], parent: npt.NDArray[np.intp]) -> Edges:
    """``(N - 1, 2)`` parent -> child links, in DFS order."""
    children = order[1:]
    return np.stack([parent[children], children], axis=1).astype(np.int64).reshape(-1, 2)


def edge_lengths(positions: Points2D, edges: Edges) -> npt.NDArray[np.float64]:
    """``(E,)`` length of each link at ``positions`` [map units]."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    return np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
