"""pymunk physics: static polygon obstacles, boundary walls, velocity-driven robot discs.

Robots are dynamic circle bodies with infinite moment and no friction. Each
physics step they take the velocity commanded through :meth:`Physics.step`; the
command is applied inside ``body.velocity_func``, i.e. during pymunk's velocity
integration, so the contact solver that runs after it can still push a robot out
of a wall. (Setting ``body.velocity`` before ``Space.step`` bypasses that and lets
robots sink into walls and tunnel through thin ones.)

The callback is a cffi callback set on the Chipmunk body directly
(``cpBodySetVelocityUpdateFunc``): it writes the command with ``cpBodySetVelocity`` and
skips what pymunk's own ``velocity_func`` route adds per robot and substep (looking the
``Body`` up from its handle, a ``Vec2d`` for the gravity, the attribute and property
setters), which was 40 % of a step. It sets the same velocity at the same
moment, so every position is bit for bit the same. Where cffi cannot make a callback
(some hardened platforms refuse writable-executable memory) the pymunk route is used.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pymunk

from core.types import Points2D
from sim.world import World

OBSTACLE_CATEGORY = 0b01
ROBOT_CATEGORY = 0b10
OBSTACLE_TYPE = 1
ROBOT_TYPE = 2

WALL_THICKNESS = 50.0
"""Thickness of the four boundary boxes outside the map [map units]."""

ROBOT_MASS = 1.0
SOLVER_ITERATIONS = 20


def raw_velocity_callback(function: Callable[[object, object, float, float], None]) -> object:
    """A C ``cpBodyVelocityFunc`` calling ``function(body pointer, gravity, damping, dt)``."""
    return pymunk.ffi.callback("cpBodyVelocityFunc", function)


class Physics:
    """A pymunk ``Space`` holding the world's obstacles and the pack.

    Args:
        world: the ground truth.
        starts: ``(N, 2)`` initial robot centres [map units].
        radius: robot radius [map units].
        max_speed: speed cap [map units/s].
        dt: fixed control step [s]; ``max_speed * dt`` must be below ``radius``.
        substeps: pymunk steps per control step (see the module docstring).
    """

    def __init__(
        self, world: World, starts: Points2D, radius: float, max_speed: float, dt: float, substeps: int = 4
    ) -> None:
        if max_speed * dt >= radius:
            raise ValueError(f"physics_dt={dt!r}: max_speed*dt = {max_speed * dt:g} must be below radius {radius:g}")
        self.radius = radius
        self.max_speed = max_speed
        self.dt = dt
        self.substeps = substeps
        self.space = pymunk.Space()
        self.space.iterations = SOLVER_ITERATIONS
        self.space.collision_slop = 0.05
        self._add_obstacles(world)
        # The capped command of each robot as Python floats, refreshed once per step:
        # the callbacks (N per substep) then only read a tuple.
        self._commands: list[tuple[float, float]] = [(0.0, 0.0)] * len(starts)
        self._raw_bodies: list[object] = []  # each body's Chipmunk pointer, for :attr:`positions`
        self.bodies = [self._add_robot(index, start) for index, start in enumerate(np.asarray(starts, float))]
        self.obstacle_contacts = 0
        self.space.on_collision(ROBOT_TYPE, OBSTACLE_TYPE, begin=self._count_contact)
        self.steps = 0
        self.base: pymunk.Body | None = None
        """The base station's kinematic body (``sim/base.py``), or None."""

    def _add_obstacles(self, world: World) -> None:
        static = self.space.static_body
        shape_filter = pymunk.ShapeFilter(categories=OBSTACLE_CATEGORY)
        w, h, t = world.width, world.height, WALL_THICKNESS
        walls: list[list[tuple[float, float]]] = [
            [(-t, -t), (w + t, -t), (w + t, 0), (-t, 0)],
            [(-t, h), (w + t, h), (w + t, h + t), (-t, h + t)],
            [(-t, 0), (0, 0), (0, h), (-t, h)],
            [(w, 0), (w + t, 0), (w + t, h), (w, h)],
        ]
        outlines = walls + [[(x, y) for x, y in piece.exterior.coords[:-1]] for piece in world.convex_pieces()]
        for outline in outlines:
            shape = pymunk.Poly(static, outline)
            shape.friction = 0.0
            shape.filter = shape_filter
            shape.collision_type = OBSTACLE_TYPE
            self.space.add(shape)

    def _add_robot(self, index: int, start: np.ndarray) -> pymunk.Body:
        body = pymunk.Body(ROBOT_MASS, math.inf)
        body.position = float(start[0]), float(start[1])
        self._follow_command(body, index)
        shape = pymunk.Circle(body, self.radius)
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=ROBOT_CATEGORY)
        shape.collision_type = ROBOT_TYPE
        self.space.add(body, shape)
        return body

    def _follow_command(self, body: pymunk.Body, index: int) -> None:
        """Make ``body``'s velocity integration set its velocity to ``_commands[index]``."""
        commands, set_velocity = self._commands, pymunk.cp.cpBodySetVelocity
        try:
            def raw_follow(raw: object, gravity: object, damping: float, dt: float) -> None:
                set_velocity(raw, commands[index])

            callback = raw_velocity_callback(raw_follow)
        except (MemoryError, RuntimeError, OSError):  # no writable-executable memory: pymunk's route
            def follow_command(body: pymunk.Body, gravity: object, damping: float, dt: float) -> None:
                body.velocity = commands[index]

            body.velocity_func = follow_command
            return
        body.packexplore_velocity_callback = callback  # lives as long as the body, which the Space holds
        pymunk.cp.cpBodySetVelocityUpdateFunc(body._body, callback)

    def add_robot(self, position: Points2D) -> pymunk.Body:
        """A new robot at ``(2,)`` ``position`` (a ``robot_join`` event); it is robot ``len(bodies)``."""
        self._commands.append((0.0, 0.0))
        body = self._add_robot(len(self.bodies), np.asarray(position, dtype=float))
        self.bodies.append(body)
        return body

    def _count_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self.obstacle_contacts += 1

    @property
    def penetration_bound(self) -> float:
        """Deepest a robot can overlap an obstacle before the solver pushes it out [map units]."""
        return self.max_speed * self.dt / self.substeps

    @property
    def positions(self) -> Points2D:
        """``(N, 2)`` robot centres now [map units]."""
        raw = self._raw_bodies
        if len(raw) != len(self.bodies):
            raw = self._raw_bodies = [body._body for body in self.bodies]
        if not raw:
            return np.array([], dtype=float)
        # Chipmunk's own getter, as body.position calls it, without a Vec2d per robot
        flat: list[float] = []
        for vector in map(pymunk.cp.cpBodyGetPosition, raw):
            flat += (vector.x, vector.y)
        return np.array(flat, dtype=float).reshape(-1, 2)

    def step(self, velocities: Points2D, base_to: Points2D | None = None) -> Points2D:
        """Advance one ``dt`` with the ``(N, 2)`` commanded velocities; return the new positions.

        ``base_to``: ``(2,)`` where the base's kinematic body is at the end of the step (its
        schedule); the body moves there at constant velocity during the step.
        """
        if self.base is not None and base_to is not None:
            here = self.base.position
            self.base.velocity = (float(base_to[0]) - here.x) / self.dt, (float(base_to[1]) - here.y) / self.dt
        cap = self.max_speed
        for index, (vx, vy) in enumerate(np.asarray(velocities, dtype=float).tolist()):
            speed = math.hypot(vx, vy)
            scale = cap / speed if speed > cap else 1.0
            self._commands[index] = (vx * scale, vy * scale)
        for _ in range(self.substeps):
            self.space.step(self.dt / self.substeps)
        if self.base is not None and base_to is not None:  # exactly on schedule, no integration drift
            self.base.position = float(base_to[0]), float(base_to[1])
            self.base.velocity = 0.0, 0.0
        self.steps += 1
        return self.positions
