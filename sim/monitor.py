"""The connectivity monitor: checks the real physics positions at every physics step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.types import Points2D
from sim.connectivity import BottleneckTracker


@dataclass
class ConnectivityMonitor:
    """Counts the physics steps at which the pack is not connected under ``comm_range``.

    Attributes:
        comm_range: R_c [map units].
        violations: steps whose minimum-spanning-tree bottleneck exceeded R_c.
        min_margin: smallest ``R_c - bottleneck`` seen [map units]; negative after a violation.
        steps: how many steps were observed.
    """

    comm_range: float
    violations: int = 0
    min_margin: float = field(default=float("inf"))
    steps: int = 0
    _bottleneck: BottleneckTracker = field(default_factory=BottleneckTracker, init=False, repr=False, compare=False)

    def observe(self, positions: Points2D, distances: np.ndarray | None = None) -> float:
        """Check one step's ``(N, 2)`` positions (and their condensed pairwise
        ``distances``, if known); return this step's margin ``R_c - bottleneck``."""
        margin = self.comm_range - self._bottleneck(positions, distances)
        self.steps += 1
        self.min_margin = min(self.min_margin, margin)
        if margin < 0:
            self.violations += 1
        return margin
