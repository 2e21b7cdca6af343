"""The base station: the ``[base]`` table, its checks against the world, and its pymunk body.

The base is a node of the network that the pack must stay linked to at every physics
step (issue #16). It is *prescribed*, never planned: it drives its ``route`` at ``speed``
from ``start_time`` (``core.nodes.Waypoints``), and every layer reads the same schedule:
the physics moves a kinematic body along it, the monitor counts links through it, the
planner and trajopt keep a robot within range of where it will be.

The body is kinematic, so obstacles and robots do not stop it, and its shape neither
collides with the robots nor reflects the lidar: it is a radio on a vehicle whose own
road is clear, not an obstacle of the pack's map. Its route is checked against the true
obstacles when the world is built (:func:`check_route`), so it never drives through one.

``base_stop`` and ``base_resume`` events (``sim/events.py``) pause the schedule: a
:class:`BaseClock` counts the seconds the base has actually driven, and the schedule is
evaluated at that clock, so the base resumes where it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import shapely

from core.nodes import ExternalNode, Fixed, Schedule, Waypoints
from core.types import Point2D
from sim.config import MAX_LENGTH, require

if TYPE_CHECKING:
    import pymunk

BASE_CATEGORY = 0b100
"""pymunk category of the base's shape; nothing collides with it and the lidar ignores it."""


@dataclass(frozen=True)
class BaseConfig:
    """A base station that drives a route on a known schedule (``[base]``).

    An empty ``route`` (the default) means no base: the table is then left out of the
    resolved scenario, so a scenario without ``[base]`` keeps its text and hash.

    Attributes:
        route: ``[[x, y], ...]`` waypoints, inside the map and clear of obstacles by
            ``radius`` [map units].
        speed: [map units/s]; 0 means fixed at the first waypoint.
        start_time: sim time it leaves the first waypoint [s].
        loop: drive back to the first waypoint and round again, forever.
        radius: the base's footprint, kept clear of obstacles along the route [map units].
    """

    route: tuple[tuple[float, float], ...] = ()
    speed: float = 0.0
    start_time: float = 0.0
    loop: bool = False
    radius: float = 1.0

    def __post_init__(self) -> None:
        require(0 <= self.speed <= MAX_LENGTH, "speed", self.speed, f"map units per second in [0, {MAX_LENGTH:g}]")
        require(0 <= self.start_time <= MAX_LENGTH, "start_time", self.start_time, f"seconds in [0, {MAX_LENGTH:g}]")
        require(0 < self.radius <= MAX_LENGTH, "radius", self.radius, f"a number in (0, {MAX_LENGTH:g}]")
        if not self.route:  # a [base] with settings but no route would silently be no base at all
            given = [f"{key} = {getattr(self, key)!r}" for key in ("speed", "start_time", "loop", "radius")
                     if getattr(self, key) != getattr(BaseConfig, key)]  # fmt: skip
            require(not given, "route", [],
                    f"expected at least one [x, y] waypoint (the table sets {', '.join(given)})")  # fmt: skip

    @property
    def present(self) -> bool:
        """True when the scenario has a base (a non-empty route)."""
        return bool(self.route)

    def schedule(self) -> Schedule:
        """Where the base is at every driven second: ``Fixed`` or ``Waypoints``."""
        if self.speed == 0 or len(self.route) == 1:
            return Fixed(self.route[0])
        return Waypoints(self.route, self.speed, self.start_time, self.loop)


def check_route(config: BaseConfig, width: float, height: float, obstacles: shapely.Geometry | None) -> None:
    """Raise ``ValueError("route[k]=...: ...")`` for a waypoint or leg off the map or through an obstacle.

    A leg (the segment from waypoint k - 1 to k, and the closing leg of a loop) that comes
    within ``radius`` of an obstacle is reported at its end waypoint ``k``.
    """
    radius = config.radius
    route = [(float(x), float(y)) for x, y in config.route]

    def refuse(index: int, accepted: str) -> ValueError:
        x, y = route[index]
        return ValueError(f"route[{index}]=[{x:g}, {y:g}]: {accepted}")

    for index, (x, y) in enumerate(route):
        if not (radius <= x <= width - radius and radius <= y <= height - radius):
            raise refuse(index, f"a waypoint inside the {width:g}x{height:g} map, radius = {radius:g} from its edge")
    if obstacles is None or shapely.is_empty(obstacles):
        return
    for index, (x, y) in enumerate(route):
        if shapely.Point(x, y).distance(obstacles) < radius:
            raise refuse(index, f"a waypoint at least radius = {radius:g} from every obstacle")
    legs = [(index, route[index - 1], route[index]) for index in range(1, len(route))]
    if config.loop and len(route) > 1:
        legs.append((0, route[-1], route[0]))
    for index, start, end in legs:
        if start != end and shapely.LineString([start, end]).distance(obstacles) < radius:
            previous = index - 1 if index else len(route) - 1
            raise refuse(index, f"a leg from route[{previous}] clear of obstacles by radius = {radius:g} "
                                "(this one runs through one)")  # fmt: skip


class BaseClock:
    """The base's driven time: the sim time minus every second it was stopped.

    Args:
        config: the base.
    """

    def __init__(self, config: BaseConfig) -> None:
        self.config = config
        self._schedule = config.schedule()
        self._driven = 0.0  # driven seconds at the last resume (or at sim time 0)
        self._since = 0.0  # sim time of the last resume
        self.stopped = False

    def driven(self, sim_time: float) -> float:
        """Seconds of the schedule played by ``sim_time`` [s]."""
        return self._driven if self.stopped else self._driven + (sim_time - self._since)

    def stop(self, sim_time: float) -> None:
        """The base stops where it is (``base_stop``); a no-op when already stopped."""
        if not self.stopped:
            self._driven = self.driven(sim_time)
            self.stopped = True

    def resume(self, sim_time: float) -> None:
        """The base drives on from where it stopped (``base_resume``)."""
        if self.stopped:
            self._since = sim_time
            self.stopped = False

    def position(self, sim_time: float) -> Point2D:
        """``(2,)`` where the base is at ``sim_time`` [map units]."""
        return self._schedule.position_at(self.driven(sim_time))

    def node(self, sim_time: float) -> ExternalNode:
        """The base as the planner sees it at ``sim_time``: its schedule from now on, as known now.

        A stopped base is fixed where it stands (its resume is a scripted fault, not a plan).
        """
        if self.stopped or self._schedule.fixed:
            point = self.position(sim_time)
            return ExternalNode("base", Fixed((float(point[0]), float(point[1]))), sim_time)
        return ExternalNode("base", _Shifted(self._schedule, sim_time - self.driven(sim_time)), sim_time)


@dataclass(frozen=True)
class _Shifted:
    """A schedule delayed by ``delay`` seconds (the base's stops so far)."""

    schedule: Schedule
    delay: float

    @property
    def fixed(self) -> bool:
        return self.schedule.fixed

    def position_at(self, time: float) -> Point2D:
        return self.schedule.position_at(time - self.delay)


def add_base_body(space: pymunk.Space, config: BaseConfig, position: Point2D) -> pymunk.Body:
    """A kinematic body with a non-colliding circle of ``config.radius`` at ``position``."""
    import pymunk  # here: the scenario parser imports this module, and needs no physics
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    body.position = float(position[0]), float(position[1])
    shape = pymunk.Circle(body, config.radius)
    shape.sensor = True
    shape.filter = pymunk.ShapeFilter(categories=BASE_CATEGORY, mask=0)
    space.add(body, shape)
    return body

