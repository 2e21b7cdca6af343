"""The connectivity monitor: checks the real physics positions at every physics step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.comm import CommModel
from core.types import Points2D
from sim.connectivity import BottleneckTracker


@dataclass
class ConnectivityMonitor:
    """Counts the physics steps at which the pack is not connected under ``model``.

    The pack's margin is the model's margin of the largest edge of a minimum spanning
    tree of the link costs (``sim/connectivity.py``); for the disc that is ``R_c -`` the
    largest distance of a Euclidean minimum spanning tree, tracked incrementally.

    Attributes:
        model: the comm model, built for the true obstacles.
        violations: steps whose pack margin was negative (the pack was split), outside the
            reconnect windows of scripted events.
        excused: split steps inside such a window (``disconnected_by_event_steps``).
        min_margin: smallest pack margin seen outside reconnect windows, in ``model.margin_unit``;
            negative after a violation.
        steps: how many steps were observed.
    """

    model: CommModel
    violations: int = 0
    excused: int = 0
    min_margin: float = field(default=float("inf"))
    steps: int = 0
    _bottleneck: BottleneckTracker = field(default_factory=BottleneckTracker, init=False, repr=False, compare=False)

    def observe(self, positions: Points2D, distances: np.ndarray | None = None, excused: bool = False) -> float:
        """Check one step's ``(N, 2)`` positions (and their condensed pairwise
        ``distances``, if known); return this step's pack margin. ``excused``: a scripted
        event split the network and it has not rejoined yet."""
        costs = self.model.pair_costs(positions, distances)
        margin = float(self.model.margin_of(self._bottleneck(positions, costs)))
        self.steps += 1
        if not excused:  # a split a scripted event caused is not the pack's margin
            self.min_margin = min(self.min_margin, margin)
        if margin < 0 and excused:
            self.excused += 1
        elif margin < 0:
            self.violations += 1
        return margin
