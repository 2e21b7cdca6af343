"""The network's nodes outside the pack: a base station, fixed or moving on a known schedule.

An external node is a vertex of the connection graph whose position is *given*, not
planned: the pack must stay linked to it, and no planner may move it. Its schedule is a
known plan (a road, a walked corridor), not something sensed, so a planner may ask where
the node will be at any future time.

The kernel holds the type because every layer meets it: the planner keeps a node in its
connection tree, the trajectory stage will constrain the links to it along its given
trajectory, and the simulation will move it (issue #16).

Vertex indices: wherever robots and external nodes share one index space (a plan's
``external_edges``), the N robots come first and node ``k`` is vertex ``N + k``.

>>> base = ExternalNode("base", Fixed((10.0, 20.0)))
>>> base.position.tolist(), base.position_after(60.0).tolist(), base.fixed
([10.0, 20.0], [10.0, 20.0], True)
>>> road = ExternalNode("truck", Waypoints([(0.0, 0.0), (10.0, 0.0)], speed=2.0), time=1.0)
>>> road.position.tolist(), road.position_after(2.0).tolist(), road.position_after(100.0).tolist()
([2.0, 0.0], [6.0, 0.0], [10.0, 0.0])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from core.polyline import arc_lengths
from core.types import Point2D, Points2D


class Schedule(Protocol):
    """Where a node is at every sim time: a known plan."""

    @property
    def fixed(self) -> bool:
        """True when the node never moves (then ``position_at`` is the same at every time)."""
        ...

    def position_at(self, time: float) -> Point2D:
        """``(2,)`` the node's position at sim time ``time`` [s] [map units]."""
        ...


@dataclass(frozen=True)
class Fixed:
    """A node that stands still: a fixed base station.

    Attributes:
        point: ``(2,)`` where it stands [map units].
    """

    point: tuple[float, float]

    @property
    def fixed(self) -> bool:
        """Always True."""
        return True

    def position_at(self, time: float) -> Point2D:
        """``(2,)`` ``point`` at every time [map units]."""
        return np.array(self.point, dtype=np.float64)


@dataclass(frozen=True)
class Waypoints:
    """A node driving a polyline at a constant speed from ``start_time``, then waiting at its end
    (or, with ``loop``, driving it again from the first waypoint).

    Attributes:
        route: ``(K, 2)`` the waypoints in order [map units].
        speed: map units per second; 0 means the node stays at the first waypoint.
        start_time: sim time it leaves the first waypoint [s].
        loop: drive back to the first waypoint and round again, forever.
    """

    route: Sequence[tuple[float, float]]
    speed: float
    start_time: float = 0.0
    loop: bool = False
    _points: Points2D = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        points = np.asarray(self.route, dtype=np.float64).reshape(-1, 2)
        if len(points) == 0 or not np.all(np.isfinite(points)):
            raise ValueError(f"route={self.route!r}: expected at least one finite [x, y] waypoint")
        if not (np.isfinite(self.speed) and self.speed >= 0):
            raise ValueError(f"speed={self.speed!r}: expected a finite speed >= 0")
        if self.loop:
            points = np.vstack([points, points[:1]])
        object.__setattr__(self, "_points", points)

    @property
    def fixed(self) -> bool:
        """True when the node cannot move: speed 0, or a single waypoint."""
        return self.speed == 0 or len(self._points) == 1 or not np.any(np.diff(self._points, axis=0))

    def position_at(self, time: float) -> Point2D:
        """``(2,)`` the point ``speed * (time - start_time)`` along the route [map units]."""
        points = self._points
        if self.fixed:
            return points[0].copy()
        cumulative = arc_lengths(points)
        arc = self.speed * max(time - self.start_time, 0.0)
        arc = arc % cumulative[-1] if self.loop else min(arc, cumulative[-1])
        return np.array([np.interp(arc, cumulative, points[:, 0]), np.interp(arc, cumulative, points[:, 1])])


@dataclass(frozen=True)
class ExternalNode:
    """One node of the network outside the pack, as a planner sees it at one planning call.

    Attributes:
        name: what the recording and the messages call it (``"base"``).
        schedule: where it is at every sim time.
        time: the sim time of this planning call [s].
        horizon: how long the coming move may last [s]: a planner that follows schedules
            places the node where it will be then (``planned_position``), and the move's
            timing keeps every link to it at every instant up to then (issue #16).
    """

    name: str
    schedule: Schedule
    time: float = 0.0
    horizon: float = 0.0

    @property
    def position(self) -> Point2D:
        """``(2,)`` where the node is now [map units]."""
        return self.schedule.position_at(self.time)

    @property
    def fixed(self) -> bool:
        """True when the node never moves."""
        return self.schedule.fixed

    def position_after(self, seconds: float) -> Point2D:
        """``(2,)`` where the node will be ``seconds`` after now [map units]."""
        return self.schedule.position_at(self.time + seconds)

    @property
    def planned_position(self) -> Point2D:
        """``(2,)`` where the node will be at the end of the coming move's horizon [map units]."""
        return self.position_after(self.horizon)


def node_positions(nodes: Sequence[ExternalNode]) -> Points2D:
    """``(K, 2)`` where each node is now [map units]."""
    return np.array([node.position for node in nodes], dtype=np.float64).reshape(-1, 2)
