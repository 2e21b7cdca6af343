"""The field's exploration metrics: times, path length and per-robot cooperation.

These follow Explore-Bench (Xu et al., "Explore-Bench: Data Sets, Metrics and Evaluations
for Frontier-based and Deep-reinforcement-learning-based Autonomous Exploration",
ICRA 2022, arXiv:2202.11931), with coverage as this project defines it (``sim/coverage.py``):

* ``t90_s``: simulated seconds until coverage first reached 90 % (read at the iteration
  boundary where ``iterations_to_coverage["0.9"]`` is counted) [s]; null if never.
* ``t_total_s``: simulated seconds until the coverage target was reached; null when the run
  ended otherwise [s].
* ``path_length_90``: summed robot travel until coverage first reached 90 % [map units].
* ``coverage_per_robot``: ``c_i = |E_i & R| / |R|`` for each robot ``i``, where ``R`` are the
  reachable free cells and ``E_i`` the cells robot ``i``'s *own* scans explored (FREE or
  OCCUPIED in a belief map fed only with its rays).
* ``overlap_ratio``: ``sum_i |E_i & R| / |(E_1 | ... | E_N) & R| - 1``: 0 when no cell was
  seen by two robots, N - 1 when every robot saw every explored cell. At full coverage the
  union is ``R`` and this is Explore-Bench's "sum of per-robot coverage - 1".
* ``coverage_std``: the population standard deviation of ``coverage_per_robot``.

**How the masks are kept.** All N masks live in one stacked belief map, robot ``i``'s
rows at ``[i * stride + 1, i * stride + 1 + H)``, and each scan goes in with one
:meth:`~planner.belief.BeliefMap.apply_scan` call, its rays shifted up by their robot's
offset: N separate maps cost three times as much, nearly all of it numpy's per-call
overhead. A pad row below and above each map takes the hits on the boundary walls that the
team map drops as off the grid; ``stride`` is a multiple of ``BLOCK`` so that no skip block
spans two robots. The boundary walls stop every ray, so ray samples stay more than 1e-8
inside the map and the shifted samples fall in the same cells as the team map's, except a
sample within about 1e-13 of a cell edge, where the shift's rounding may move it across:
the union of the masks is the team's explored set (a test checks it on whole runs).
``python -m bench episode --quick`` measures the cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.types import Mask, Scan
from planner.belief import BLOCK, BeliefMap
from sim.summary import SWATH_LEVEL, Summary

TARGET_REACHED = "coverage target reached"
MASK_CELL_BUDGET = 2**28
"""Most cells the N stacked masks may hold (one byte each: 256 MiB). Past it (e.g. 14 robots on
a 4600 x 4600 map) the per-robot fields are null rather than the run running out of memory."""


@dataclass
class ExplorationMetrics:
    """Per-robot explored masks and the moments the metrics are read at.

    Args:
        robots: N.
        width: map width [cells].
        height: map height [cells].
        reachable: ``(H, W)`` the reachable free cells (``Coverage.reachable``).
    """

    robots: int
    width: int
    height: int
    reachable: Mask

    def __post_init__(self) -> None:
        self.stride = -(-(self.height + 2) // BLOCK) * BLOCK
        self.measured = self.robots * self.stride * self.width <= MASK_CELL_BUDGET
        """False when the masks would exceed ``MASK_CELL_BUDGET``: no per-robot fields then."""
        self._stacked = BeliefMap.empty(self.width, self.robots * self.stride if self.measured else 0)
        self._shift: np.ndarray | None = None
        self.t90_s: float | None = None
        self.path_length_90: float | None = None

    def apply_scan(self, scan: Scan) -> None:
        """Mark each robot's share of ``scan`` (rays grouped robot by robot, as the lidar returns them)."""
        if not self.measured:
            return
        if self._shift is None or len(self._shift) != len(scan.origins):
            rays = len(scan.origins) // self.robots
            shift = np.zeros((len(scan.origins), 2))
            shift[:, 1] = np.repeat(np.arange(self.robots) * self.stride + 1.0, rays)
            self._shift = shift
        self._stacked.apply_scan(Scan(scan.origins + self._shift, scan.endpoints + self._shift, scan.hits))

    def add_robot(self) -> None:
        """A robot joined (a ``robot_join`` event): one more mask, empty, below the others."""
        old = self._stacked
        self.robots += 1
        self._stacked = BeliefMap.empty(self.width, self.robots * self.stride)
        self._stacked.cells[: old.cells.shape[0]] = old.cells
        self._stacked.cells_changed()
        self._shift = None

    def explored(self) -> npt.NDArray[np.bool_]:
        """``(N, H, W)`` each robot's explored cells ``E_i``."""
        known = self._stacked.known.reshape(self.robots, self.stride, self.width)
        return known[:, 1 : self.height + 1, :]

    def note(self, coverage: float, sim_time: float, travelled: float) -> None:
        """Record the 90 % moment the first time ``coverage`` reaches it (same test as the iteration count)."""
        if self.t90_s is None and coverage >= SWATH_LEVEL - 1e-12:
            self.t90_s = sim_time
            self.path_length_90 = travelled

    def coverage_per_robot(self) -> list[float]:
        """``c_i = |E_i & R| / |R|`` for every robot (1.0 each on a map with nothing reachable)."""
        total = int(np.count_nonzero(self.reachable))
        if total == 0:
            return [1.0] * self.robots
        counts = np.count_nonzero(self.explored() & self.reachable, axis=(1, 2))
        return [float(count) / total for count in counts]

    def overlap_ratio(self) -> float | None:
        """``sum_i |E_i & R| / |union_i E_i & R| - 1``; None while nothing reachable is explored."""
        explored = self.explored() & self.reachable
        union = int(np.count_nonzero(explored.any(axis=0)))
        return float(np.count_nonzero(explored)) / union - 1.0 if union else None

    def finish(self, summary: Summary) -> None:
        """Write the metrics into ``summary`` (its ``termination`` and ``sim_time`` already set)."""
        summary.t90_s = self.t90_s
        summary.path_length_90 = self.path_length_90
        summary.t_total_s = summary.sim_time if summary.termination == TARGET_REACHED else None
        if not self.measured:
            summary.coverage_per_robot, summary.coverage_std, summary.overlap_ratio = [], None, None
            return
        per_robot = self.coverage_per_robot()
        summary.coverage_per_robot = per_robot
        summary.coverage_std = float(np.std(per_robot)) if per_robot else None
        summary.overlap_ratio = self.overlap_ratio()
