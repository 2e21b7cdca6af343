"""The pack tied to a fixed base station (the constraint of the paper's refs [1], [2]).

The base station is one fixed external node (``core/nodes.py``) at the pack's start
centroid, handed to the pack planner with the robots on every call. The pack planner
keeps it in its connection tree natively (``planner/placement.py``): the base is a tree
vertex that never moves, the DFS may root at it and places its children within the
link range of it, a stuck or holding DFS is walked again from it, the pack draws in
toward it, and it is never Algorithm 3's leader. Algorithm 3 follows the paper's chain
(``follow = "dfs"`` in effect): the convoy would move every vertex, the base too.

The plan's ``external_edges`` count this planner's base as node 0 (vertex N), before
any nodes passed in.

In a run this class is not used (issue #16): the loop makes ``fixed-base`` the pack
planner with the run's own base, a base of speed 0 at the start centroid
(``sim/network.py``), so the monitor counts links through the base and trajopt holds
the links to it in transit. This class is the same planner for callers without a run
(tests, other tools): it adds that base itself.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from core.nodes import ExternalNode, Fixed
from core.types import Points2D
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.interface import PackPlan
from planner.pack import PackPlanner
from planner.spec import PackSpec


class FixedBasePlanner:
    """The pack planner with a base station fixed at the start centroid.

    Args:
        config: the pack planner's tuning.
        spec: the pack's ranges and robot radius.

    Attributes:
        pack: the pack planner that plans for the robots and the base.
        base: the base station, set on the first ``plan`` call.
    """

    name = "fixed-base"

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        self.pack = PackPlanner(config, spec)
        self.base: ExternalNode | None = None

    @property
    def link_range(self) -> float:
        """R_c * (1 - margin) [map units]."""
        return self.pack.link_range

    def plan(
        self, belief: BeliefMap, positions: Points2D, external_nodes: Sequence[ExternalNode] = ()
    ) -> PackPlan:
        """Plan for the robots, keeping linked to the base (and to ``external_nodes``)."""
        if self.base is None:
            centroid = np.asarray(positions, dtype=np.float64).reshape(-1, 2).mean(axis=0)
            self.base = ExternalNode("base", Fixed((float(centroid[0]), float(centroid[1]))))
        return self.pack.plan(belief, positions, (self.base, *external_nodes))
