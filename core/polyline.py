"""Polyline arithmetic that every layer shares: arc lengths, a polyline's length, the point at
an arc length.

A polyline is a ``(K, 2)`` array of vertices [map units]; K = 1 is a robot that stays. One
function per quantity, so that the planner, the trajectory stage, the network's nodes and the
simulation compute an arc length with the same float operations (bit for bit).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.types import Point2D, Points2D


def arc_lengths(path: Points2D) -> npt.NDArray[np.float64]:
    """``(K,)`` cumulative arc length at each vertex of a ``(K, 2)`` polyline [map units]."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


def point_along(path: Points2D, arc_length: float) -> tuple[Point2D, Points2D]:
    """The point ``arc_length`` along a polyline, and the polyline up to it.

    Returns the end point and the whole path when the path is shorter.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) == 1:
        return path[0].copy(), path.copy()
    lengths = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    if arc_length >= cumulative[-1]:
        return path[-1].copy(), path.copy()
    arc_length = max(arc_length, 0.0)
    segment = int(np.searchsorted(cumulative, arc_length, side="right")) - 1
    fraction = (arc_length - cumulative[segment]) / max(lengths[segment], 1e-12)
    point = path[segment] + fraction * (path[segment + 1] - path[segment])
    return point, np.vstack([path[: segment + 1], point])


def path_length(path: Points2D) -> float:
    """Length of a ``(K, 2)`` polyline [map units]."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
