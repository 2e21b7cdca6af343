"""Hand-built grid worlds and a numpy grid lidar for the planner's tests.

The planner must not see ``sim``'s ground truth; these helpers stand in for it in
unit tests, so they stay small and obviously right rather than fast.
"""

from __future__ import annotations

import numpy as np

from core.types import Points2D, Scan
from planner.belief import FREE, OCCUPIED, BeliefMap


def boxes_world(width: int, height: int, boxes: list[tuple[int, int, int, int]]) -> np.ndarray:
    """``(H, W)`` occupied mask with each ``(x0, y0, x1, y1)`` box filled (cells x0..x1-1)."""
    occupied = np.zeros((height, width), dtype=bool)
    for x0, y0, x1, y1 in boxes:
        occupied[y0:y1, x0:x1] = True
    return occupied


def grid_scan(occupied: np.ndarray, positions: Points2D, sensing_range: float, rays: int = 180) -> Scan:
    """A lidar sweep marched on the grid in quarter-cell steps; the map's edge stops rays."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    height, width = occupied.shape
    angles = np.arange(rays) * (2 * np.pi / rays)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    origins = np.repeat(positions, rays, axis=0)
    steps = np.arange(1, int(sensing_range / 0.25) + 1) * 0.25
    samples = origins[:, None, :] + np.tile(directions, (len(positions), 1))[:, None, :] * steps[None, :, None]
    cols = np.floor(samples[..., 0]).astype(int)
    rows = np.floor(samples[..., 1]).astype(int)
    outside = (cols < 0) | (cols >= width) | (rows < 0) | (rows >= height)
    blocked = outside.copy()
    blocked[~outside] = occupied[rows[~outside], cols[~outside]]
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(steps))
    hits = first < len(steps)
    length = np.where(hits, steps[np.minimum(first, len(steps) - 1)] - 0.125, sensing_range)
    endpoints = origins + np.tile(directions, (len(positions), 1)) * length[:, None]
    # A hit on the map's edge is not an obstacle.
    edge = hits & outside[np.arange(len(first)), np.minimum(first, len(steps) - 1)]
    return Scan(origins=origins, endpoints=endpoints, hits=hits & ~edge)


def known_belief(occupied: np.ndarray, known: np.ndarray | None = None) -> BeliefMap:
    """A belief that knows the cells in ``known`` (all by default) exactly."""
    belief = BeliefMap.empty(occupied.shape[1], occupied.shape[0])
    known = np.ones_like(occupied) if known is None else known
    belief.cells[known] = np.where(occupied[known], OCCUPIED, FREE)
    return belief


def random_boxes(rng: np.random.Generator, width: int, height: int, count: int, size: int = 40) -> np.ndarray:
    """``count`` random axis-aligned boxes up to ``size`` cells on a side."""
    boxes = []
    for _ in range(count):
        w, h = rng.integers(4, size, size=2)
        x, y = rng.integers(0, width - w), rng.integers(0, height - h)
        boxes.append((int(x), int(y), int(x + w), int(y + h)))
    return boxes_world(width, height, boxes)
