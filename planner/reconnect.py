"""Reconnect first: after a scripted fault splits the network, rejoin it before exploring.

A robot that fails, or a drop of R_c, can split the network (the working robots and the
external nodes, e.g. the base) into groups that no longer reach one another. Then the
planner's first job is to rejoin them by the shortest joint motion (issue #16). Two
moves are candidates:

* the *joining* of ``planner/joining.py``: every group translates rigidly along a straight
  line (the base's group stays) so that the groups' bridges close; it is the least-time
  motion of that family (the longest displacement, ties by the total; its docstring
  defines "shortest" exactly), when one is clear of the known obstacles;
* the pack's *draw-in* (``Placement.contract``) rooted in the *main* group, the one that
  holds the first external node (the base), or without nodes the largest: the spanning
  tree bridges the groups by their shortest gaps (``planner.graph.spanning_tree``), and
  every robot heads along its shortest known path for its parent's new position,
  stopping short of it, so a stray group walks back toward the main group behind its
  nearest member. It goes round obstacles that block a straight translation.

The joining is taken when the draw-in does not rejoin the network at its targets, or
when it is no longer than the draw-in: (longest path, total path length) compared in that
order, a robot's path length being what it drives. So the chosen move is never longer
than the draw-in whenever the draw-in rejoins the network, and it rejoins the network
whenever either does. Decision: while a node moves (a base driving its road), only the
draw-in is used: the base's group must then follow the base, which no rigid translation
of it does. (Tried: the base's group on its draw-in and the others translating to meet it.
Path length then misjudges time, since a move that rejoins only when the base arrives at
the end of the horizon looks short; on ``convoy-sparse`` with R_c 35 -> 26 at 30 s it took
5.2 s to reconnect, the draw-in 1.55 s.)

Safety: the links that hold stay held. The plan's ``tree_edges`` keep only the links
inside a group (a forest), which the trajectory stage holds within the transit range as
always (a translated group keeps each of them exactly as long); the bridges are what the
move closes, so they are left out of its constraints.

*Why it ends.* A joining rejoins the network in one move, unless the trajectory stage
cuts it short (then the next round plans the rest from where the pack stopped). The
draw-in shortens every bridge by the move along its shortest path, unless the move is
cut to nothing or nobody can move (then the draw-in holds); the pack planner then
explores with what it has, and the run's iteration limit ends a network split for good
(a robot walled off on the known map).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import connected_components

from core.comm import CommModel
from core.polyline import path_length
from core.types import Points2D
from planner.graph import connection_graph, edge_lengths, is_connected, spanning_tree, tree_edges
from planner.interface import PackPlan
from planner.joining import shortest_joining
from planner.placement import Placement
from planner.round import Round, package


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
    draw_in = placement.contract(round_, root, "frontier")
    inside = labels[draw_in.tree_edges[:, 0]] == labels[draw_in.tree_edges[:, 1]]
    draw_in = replace(draw_in, tree_edges=draw_in.tree_edges[inside].copy())
    if round_.node_targets is not None and np.any(round_.node_targets != round_.positions[round_.robot_count :]):
        return draw_in  # a node drives on: its group follows it (module docstring)
    targets = shortest_joining(
        round_.positions, labels, round_.robot_count, round_.roadmap, placement.comm_model,
        placement.link_range, placement.min_separation,
    )  # fmt: skip
    if targets is None:
        return draw_in
    joining = _translation_plan(placement, round_, root, labels, targets)
    robots = round_.robot_count
    if rejoins(draw_in, placement) and motion_cost(draw_in, robots) < motion_cost(joining, robots):
        return draw_in
    return joining


def motion_cost(plan: PackPlan, robot_count: int) -> tuple[float, float]:
    """(longest, total) path length of the robots of ``plan`` [map units]: its time at full speed, then its work."""
    lengths = [path_length(path) for path in plan.paths[:robot_count]]
    return max(lengths, default=0.0), float(sum(lengths))


def rejoins(plan: PackPlan, placement: Placement) -> bool:
    """True when the targets of ``plan`` (every vertex) are one network within the link range."""
    return is_connected(plan.targets, placement.comm_model, placement.link_range)


def _translation_plan(
    placement: Placement, round_: Round, root: int, labels: npt.NDArray[np.intp], targets: Points2D
) -> PackPlan:
    """The joining's ``targets`` as a plan: straight paths, the links inside each group kept."""
    round_.reset()
    here = round_.positions
    round_.targets = np.asarray(targets, dtype=np.float64).copy()
    round_.paths = [
        np.stack([here[v], targets[v]]) if np.any(targets[v] != here[v]) else here[v][None].copy()
        for v in range(len(here))
    ]
    order, parent = spanning_tree(here, root, placement.link_range, placement.comm_model)
    edges = tree_edges(order, parent)
    edges = edges[labels[edges[:, 0]] == labels[edges[:, 1]]]
    # a translated group keeps every inner link as long as it is now, which may exceed the link range
    longest = max(placement.link_range, float(edge_lengths(here, edges).max(initial=0.0)))
    return package(round_, root, "frontier", None, edges, longest)
