"""Reconnect first: after a scripted fault splits the network, rejoin it before exploring.

A robot that fails, or a drop of R_c, can split the network (the working robots and the
external nodes, e.g. the base) into groups that no longer reach one another. Then the
planner's first job is to rejoin them (issue #16). The move is the pack's draw-in
(``Placement.contract``) rooted in the *main* group, the one that holds the first
external node (the base), or without nodes the largest: the spanning tree bridges the
groups by their shortest gaps (``planner.graph.spanning_tree``), and every robot heads
along its shortest known path for its parent's new position, stopping short of it, so a
stray group walks back toward the main group behind its nearest member.

Safety: the links that hold stay held. The plan's ``tree_edges`` keep only the links
inside a group (a forest), which the trajectory stage holds within the transit range as
always; the bridges are what the move closes, so they are left out of its constraints.

*Why it ends.* Each round shortens every bridge by the move along its shortest path,
unless the move is cut to nothing or nobody can move (then the draw-in holds); the
pack planner then explores with what it has, and the run's iteration limit ends a
network split for good (a robot walled off on the known map).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import connected_components

from core.comm import CommModel
from core.types import Points2D
from planner.graph import connection_graph
from planner.interface import PackPlan
from planner.placement import Placement
from planner.round import Round


def network_groups(vertices: Points2D, model: CommModel) -> npt.NDArray[np.intp]:
    """``(V,)`` the group (connected component under ``model``) of each vertex."""
    _, labels = connected_components(connection_graph(vertices, model), directed=False)
    return np.asarray(labels, dtype=np.intp)


def reconnect_plan(placement: Placement, round_: Round, current: Points2D) -> PackPlan | None:
    """The reconnect move of ``round_``, or None when the network is connected.

    Args:
        placement: the pack planner's placement.
        round_: this call's round (robots, then external nodes).
        current: ``(V, 2)`` where every vertex is now (a moving node's ``round_`` position is
            where it will be; a split is judged where it is now) [map units].
    """
    labels = network_groups(current, placement.comm_model)
    if labels.max(initial=0) == 0:
        return None
    root = round_.first_node
    if root is None:
        main = int(np.argmax(np.bincount(labels)))
        root = int(np.flatnonzero(labels == main)[0])
    plan = placement.contract(round_, root, "frontier")
    edges = plan.tree_edges
    inside = labels[edges[:, 0]] == labels[edges[:, 1]]
    return replace(plan, tree_edges=edges[inside].copy())
