"""Frontier clusters and the blacklist of goals the pack failed to reach (Algorithm 3).

Frontier cells (FREE cells touching UNKNOWN ones) are grouped into 8-connected
clusters, and long clusters are cut into tiles of about R_s on a side, so each goal
stands for what one scan can see. A cluster's goal is its admissible cell (clear of
the inflated obstacles) nearest to its centroid; a cluster with no admissible cell
cannot be visited and is skipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.ndimage as ndimage

from core.types import Point2D, Points2D
from planner.belief import BeliefMap
from planner.paths import Roadmap

EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class FrontierGoals:
    """Candidate goals for Algorithm 3.

    Attributes:
        points: ``(G, 2)`` one admissible goal per cluster [map units].
        sizes: ``(G,)`` frontier cells in each cluster.
    """

    points: Points2D
    sizes: npt.NDArray[np.intp]


def frontier_goals(belief: BeliefMap, roadmap: Roadmap, tile: float, min_cells: int) -> FrontierGoals:
    """Cluster the belief's frontier and pick one goal per cluster.

    Args:
        belief: the pack's map.
        roadmap: its inflated obstacles, for admissibility.
        tile: clusters are cut into tiles this wide [map units]; R_s is a good value.
        min_cells: clusters with fewer frontier cells are ignored.
    """
    frontier = belief.frontier_mask()
    labels, _ = ndimage.label(frontier, structure=EIGHT_CONNECTED)
    rows, cols = np.nonzero(frontier)
    if len(rows) == 0:
        return FrontierGoals(np.empty((0, 2)), np.empty(0, dtype=np.intp))
    tiles_across = int(np.ceil(belief.width / tile)) + 1
    tile_index = (rows // int(tile)) * tiles_across + cols // int(tile)
    _, cluster = np.unique(labels[rows, cols].astype(np.int64) * tiles_across**2 + tile_index, return_inverse=True)
    sizes = np.bincount(cluster)
    centres = np.stack([cols + 0.5, rows + 0.5], axis=1)
    sums = np.stack([np.bincount(cluster, centres[:, 0]), np.bincount(cluster, centres[:, 1])], axis=1)
    centroid = sums / sizes[:, None]
    large = sizes[cluster] >= min_cells
    clear = np.zeros(len(rows), dtype=bool)
    clear[large] = roadmap.is_clear(centres[large])
    if not clear.any():
        return FrontierGoals(np.empty((0, 2)), np.empty(0, dtype=np.intp))
    spread = np.linalg.norm(centres - centroid[cluster], axis=1)
    chosen = np.flatnonzero(clear)
    order = chosen[np.lexsort((spread[chosen], cluster[chosen]))]
    first = order[np.concatenate([[True], cluster[order][1:] != cluster[order][:-1]])]
    return FrontierGoals(centres[first], sizes[cluster[first]].astype(np.intp))


@dataclass
class Blacklist:
    """Goals the pack failed to reach, as explore_lite keeps them.

    A goal whose attempts failed ``limit`` times is blacklisted; any later goal within
    ``radius`` of it is refused.

    Attributes:
        radius: how close two goals must be to count as the same place [map units].
        limit: failed attempts before a goal is blacklisted.
    """

    radius: float
    limit: int
    failures: list[tuple[Point2D, int]] = field(default_factory=list)
    banned: list[Point2D] = field(default_factory=list)

    def allowed(self, points: Points2D) -> npt.NDArray[np.bool_]:
        """``(G,)`` True where a goal is not near any blacklisted one."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not self.banned:
            return np.ones(len(points), dtype=bool)
        distance = np.linalg.norm(points[:, None, :] - np.asarray(self.banned)[None], axis=2)
        return ~np.any(distance <= self.radius, axis=1)

    def fail(self, goal: Point2D) -> bool:
        """Count one failed attempt at ``goal``; True if that blacklists it."""
        goal = np.asarray(goal, dtype=np.float64)
        for index, (point, count) in enumerate(self.failures):
            if np.linalg.norm(point - goal) <= self.radius:
                self.failures[index] = (point, count + 1)
                if count + 1 >= self.limit:
                    self.banned.append(point)
                    del self.failures[index]
                    return True
                return False
        if self.limit <= 1:
            self.banned.append(goal)
            return True
        self.failures.append((goal, 1))
        return False
