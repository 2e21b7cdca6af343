"""Executing one move: time the plan, check it, track it in physics under the guard.

The :class:`Tracker` is the part of :class:`sim.loop.Episode` that turns a plan into motion
(steps 4-6 of an iteration, ``sim/loop.py``): ``plan_motion`` times the paths, the checker
vets the trajectory, and every physics step commands each robot the velocity that puts it on
the trajectory, feeds the connectivity monitor the real positions, scans every
``sensing.every`` steps and fires the scripted events that fall due. The guard halts the
pack on one step when a robot drifts more than ``deviation_limit`` or a path runs into an
obstacle just seen. With a moving base the tracker also waits for it at a corner just ahead
and, when no timing of a move keeps up with it, escorts it (every distance kept) or strings the
pack behind it in a column on its road (``planner/column.py``: every link within its path gap).

The Episode builds a fresh Tracker with every episode; it reads the Episode's state (physics,
network, belief, ranges), which scripted events may replace between steps.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from core.comm import pair_distances
from core.grid import FOOTPRINT_SLACK, disc_offsets
from core.log import get_logger
from core.types import Points2D
from planner.column import NoColumn, build_column, column_positions, column_reach
from planner.interface import PackPlan
from planner.paths import RoadmapCache
from sim import interrupt
from sim.connectivity import bottleneck_edge
from sim.guard import (
    LOOKAHEAD_STEPS,
    TRACKING_SPEED_FRACTION,
    blocked_robot,
    move_min_separation,
    move_transit_range,
)
from trajopt import MotionPlan, NodeMotion, Trajectory, check_trajectory, plan_motion

if TYPE_CHECKING:
    from sim.loop import Episode

__all__ = ["CORNER_WAIT_FRACTION", "Tracker"]

log = get_logger("sim.loop")  # the run's log lines keep their logger name

CORNER_WAIT_FRACTION = 0.25
"""The pack waits for the base to round a corner that is less than this fraction of a beat ahead."""


def _lengths(vectors: np.ndarray) -> np.ndarray:
    """``(N,)`` lengths of ``(N, 2)`` vectors: ``np.linalg.norm(vectors, axis=1)``'s float operations
    (``sqrt(x*x + y*y)``) without its dispatch, which costs more than the arithmetic every physics step."""
    x, y = vectors[:, 0], vectors[:, 1]
    return np.sqrt(x * x + y * y)


class Tracker:
    """Times, checks and tracks the moves of one episode.

    Args:
        episode: the episode whose robots move.

    Attributes:
        footprint: the cell offsets a robot's disc covers, for the obstacle look-ahead.
        previous_motion: the last move's motion, the next solve's warm start (None after a rebuild).
        nlp_ms: every solve's time [ms].
        base_lost: no motion keeps the link to the base: the run ends.
    """

    def __init__(self, episode: Episode) -> None:
        self.episode = episode
        self.footprint = disc_offsets(episode.scenario.pack.radius + FOOTPRINT_SLACK)
        self.previous_motion: MotionPlan | None = None
        self.nlp_ms: list[float] = []
        self.base_lost = False
        self.no_column: str | None = None
        """Why the last move that could not keep up with the base found no column (None: it did, or none was needed)."""
        self.in_column = False
        ranges = episode.ranges
        self._roadmaps = RoadmapCache(ranges.inflation, episode.scenario.pack.radius,
                                      episode.planner_config.simplify_tolerance,
                                      episode.planner_config.outline == "traced")  # fmt: skip
        self.fired = False
        """A scripted event fired on the last physics step (the move under way assumed the old network)."""
        self._vertex_index: tuple[tuple[bytes, int], np.ndarray] | None = None
        """:meth:`vertex_links`' robot index of each vertex, for the working mask and robot count it was made for."""

    def physics_step(self, velocities: Points2D, previous: Points2D) -> Points2D:
        """One physics step at ``velocities`` from ``previous``; monitor, record, sense and fire
        the events due on the way; return the new positions."""
        ep = self.episode
        if interrupt.requested():
            raise KeyboardInterrupt
        step = ep.physics.steps
        if ep.disturbance is not None:
            ep.disturbance(step, ep.physics)
        network = ep.network
        if not network.working.all():  # a failed robot stands still
            velocities = np.where(network.working[:, None], velocities, 0.0)
        positions = ep.physics.step(velocities, network.base_at((step + 1) * ep.physics.dt))
        ep.travelled += _lengths(positions - previous)
        sim_time = ep.physics.steps * ep.physics.dt
        vertices = network.vertices(positions, sim_time)
        distances = pair_distances(vertices)
        margin = ep.monitor.observe(vertices, distances, excused=network.split)
        network.observe(margin, sim_time)
        if ep.recorder is not None:
            ep.recorder.physics_step(ep.physics.steps, sim_time, positions,
                                     self.vertex_links(vertices, distances), margin,
                                     network.base_at(sim_time))  # fmt: skip
        if ep.physics.steps % ep.scenario.sensing.every == 0:
            ep.sense(positions)
        for event in network.due(sim_time, None):
            ep.faults.fire(event, sim_time)
            self.fired = True
        return positions

    def vertex_links(self, vertices: Points2D, distances: np.ndarray | None = None) -> np.ndarray:
        """The linked pairs of the network's ``vertices``, as robot indices (the base is index N)."""
        ep = self.episode
        working, bodies = ep.network.working, len(ep.physics.bodies)
        if self._vertex_index is None or self._vertex_index[0] != (working.tobytes(), bodies):
            self._vertex_index = ((working.tobytes(), bodies), np.append(np.flatnonzero(working), bodies))
        return self._vertex_index[1][ep.comm_model.links(vertices, distances)]

    def halt(self, positions: Points2D, reason: str) -> None:
        """Stop every robot on the same physics step."""
        ep = self.episode
        self.physics_step(np.zeros_like(positions), positions)
        ep.summary.halts += 1
        ep.log_event(f"halt: {reason}; replanning", "WARN")

    def blocked_robot(self, ahead: np.ndarray) -> int | None:
        """The first working robot whose ``(K, N, 2)`` upcoming positions run into a known obstacle
        (a failed robot stands in its own wreck)."""
        ep = self.episode
        alive = ep.network.vertex_robots()
        blocked = blocked_robot(ahead[:, alive], self.footprint, ep.belief)
        return None if blocked is None else int(alive[blocked])

    def execute(self, trajectory: Trajectory) -> bool:
        """Track ``trajectory`` in physics; return False if the guard halted the pack.

        Three guards stop the whole pack on one step: a robot more than
        ``deviation_limit`` off its trajectory, a path that a scan on the way
        shows running into an obstacle (the plan treated unknown space as free), and a
        scripted event firing during the move (the move was timed for the old network).
        """
        ep = self.episode
        dt = ep.physics.dt
        positions = ep.physics.positions
        steps = int(np.ceil(trajectory.duration / dt - 1e-9))
        plan_ahead = trajectory.positions_at(np.minimum((np.arange(steps) + 1) * dt, trajectory.duration))
        every = ep.scenario.sensing.every
        self.fired = False
        for k in range(steps):
            desired = plan_ahead[k]
            positions = self.physics_step((desired - positions) / dt, positions)
            if self.fired:
                # The rest of this move was timed for the network before the event (a relay that
                # moves, the old R_c, the base's old schedule): carrying it on can split the pack,
                # so the pack stops here and the next iteration plans for the network as it is.
                self.halt(positions, "a scripted event changed the network during the move")
                return False
            deviation = _lengths(positions - desired) * ep.network.working
            if deviation.max() > ep.scenario.run.deviation_limit:
                robot = int(np.argmax(deviation))
                self.halt(positions, f"r{robot} is {deviation[robot]:.2f} off its trajectory")
                return False
            if ep.physics.steps % every == 0:
                blocked = self.blocked_robot(plan_ahead[k + 1 : k + 1 + LOOKAHEAD_STEPS])
                if blocked is not None:
                    self.halt(positions, f"r{blocked}'s path runs into an obstacle just seen")
                    return False
        return True

    def move(self, plan: PackPlan) -> MotionPlan:
        """Time ``plan``'s paths, check the trajectory and track it (or halt); return the motion."""
        ep = self.episode
        sim_time = ep.physics.steps * ep.physics.dt
        plan, nodes = ep.network.full_plan(plan, ep.physics.positions, sim_time, ep.beat,
                                           ep.ranges.transit_range)  # fmt: skip
        positions = ep.physics.positions
        transit_range = move_transit_range(plan, positions, ep.ranges)
        min_separation = move_min_separation(positions, ep.ranges, plan, ep.scenario.pack.radius)
        # trajopt and the checker judge links as the planner did, on what the pack knows
        model = ep.spec.belief_model(ep.belief.cells)
        motion = plan_motion(
            positions, list(plan.paths), plan.tree_edges, transit_range=transit_range,
            max_speed=TRACKING_SPEED_FRACTION * ep.scenario.pack.max_speed,
            min_separation=min_separation, config=ep.scenario.trajopt, warm_start=self.previous_motion,
            model=model, nodes=nodes,
        )  # fmt: skip
        short = motion.trajectory.duration < ep.beat / 4  # a fallback that leaves the pack standing
        self.no_column = None
        column = False
        if nodes is not None and nodes.moving and motion.method.startswith("fallback") and short:
            # no timing of the exploring move keeps up with the base: escort it, else follow it
            # in a column on its road
            escort = self.escort(positions, nodes)
            if escort is not None:
                motion = replace(motion, trajectory=escort, method="fallback:escort")
            else:
                found = self.column(positions)
                if isinstance(found, NoColumn):
                    self.no_column = found.reason
                    log.info("no column on the base's road: %s", found.reason)
                else:
                    motion, column = replace(motion, trajectory=found, method="column"), True
        if column != self.in_column:
            self.in_column = column
            ep.log_event("the pack follows the base in a column on its road" if column
                         else "the pack leaves the column")  # fmt: skip
        self.previous_motion = None if column else motion  # a column's knots are no warm start
        log.debug("trajectory: %s, T %.2f s, solved in %.1f ms", motion.method, motion.trajectory.duration,
                  motion.solve_ms)  # fmt: skip
        if interrupt.requested():  # ipopt caught the Ctrl-C and reported a failed solve
            raise KeyboardInterrupt
        nlp = ep.summary.nlp
        nlp.solves += 1
        self.nlp_ms.append(motion.solve_ms)
        if ep.recorder is not None:
            ep.recorder.nlp_ms(motion.solve_ms)
            ep.recorder.plan(plan, motion.trajectory.positions)
        if motion.failure is not None:
            nlp.failures += 1
        if motion.method.startswith("fallback"):
            nlp.fallbacks += 1
            reason = motion.failure.reason if motion.failure is not None else ""
            ep.log_event(f"fallback {motion.method}: {reason}", "WARN")
        if column:  # checked on its own links as it was built (``Tracker.column``)
            self.execute(motion.trajectory)
            return motion
        verdict = check_trajectory(motion.trajectory, plan.tree_edges, transit_range=transit_range,
                                   min_separation=min_separation - 1e-6, model=model,
                                   nodes=nodes)  # fmt: skip
        if not verdict.ok:
            nlp.fallbacks += 1
            dropped = "" if verdict.broken_link is None else f", comm model drops link {verdict.broken_link}"
            why = f"max edge {verdict.max_edge:.2f}{dropped}"
            ep.log_event(f"trajectory rejected by the checker ({why}); halting", "ERROR")
            return motion
        if nodes is not None and nodes.moving and motion.trajectory.duration < ep.physics.dt and self.losing_base():
            self.base_lost = True  # holding would lose the base within a step: say so, do not break the link
            return motion
        self.execute(motion.trajectory)
        return motion

    def losing_base(self) -> bool:
        """True when the network splits within one physics step if the robots hold still."""
        ep = self.episode
        sim_time = (ep.physics.steps + 1) * ep.physics.dt
        vertices = ep.network.vertices(ep.physics.positions, sim_time)
        return bool(ep.comm_model.margin_of(bottleneck_edge(vertices, ep.comm_model.pair_costs(vertices))) < 0)

    def escort(self, positions: Points2D, nodes: NodeMotion) -> Trajectory | None:
        """Every working robot drives with the base for a while, or None if a known obstacle is
        in the way (or the map's edge).

        The fallback of a move that cannot keep up with a moving base, when trajopt's own
        fallback would move the pack for less than this: every robot copies the base's
        velocity, so every distance, robot to robot and robot to base, stays exactly as it
        is (the short prefix would leave the pack standing while the base drives off). It
        lasts a quarter of a beat, or to the base's next corner."""
        ep = self.episode
        duration = min(nodes.horizon, ep.beat / 4)
        steps = int(np.ceil(duration / ep.physics.dt - 1e-9))
        if steps == 0:
            return None
        duration = steps * ep.physics.dt
        velocity = nodes.velocities[0] * ep.network.working[:, None]
        times = (np.arange(steps) + 1) * ep.physics.dt
        ahead = positions[None] + times[:, None, None] * velocity[None]  # (K, N, 2)
        radius = ep.scenario.pack.radius
        size = (ep.setup.world.width - radius, ep.setup.world.height - radius)
        if np.any(ahead < radius) or np.any(ahead > size) or self.blocked_robot(ahead) is not None:
            return None
        return Trajectory(np.array([0.0, duration]), np.stack([positions, positions + duration * velocity]))

    def column(self, positions: Points2D) -> Trajectory | NoColumn:
        """The column move (``planner/column.py``): every working robot strung behind the base
        on its road, advancing at the base's speed for a beat (or to the road's end); or why not.

        The column's own links hold by its construction (and its samples are checked for
        spacing and, under a wall-aware model, for the links); here the robots' footprints
        are checked against the known obstacles and the map's edge along the way, since the
        road is clear of obstacles by the base's radius only."""
        ep = self.episode
        dt = ep.physics.dt
        sim_time = ep.physics.steps * dt
        road = ep.network.base_road(sim_time, ep.beat)
        if road is None:
            return NoColumn("the base is not driving")
        points, duration = road
        steps = int(np.floor(duration / dt + 1e-9))
        if steps == 0:
            return NoColumn("the base is at the end of its road")
        alive = ep.network.vertex_robots()
        reach = column_reach(np.vstack([positions[alive], points[:1]]), ep.ranges.transit_range,
                             ep.network.comm_range)  # fmt: skip
        column = build_column(positions[alive], points[0], points, self._roadmaps(ep.belief), reach)
        if isinstance(column, NoColumn):
            return column
        model = ep.spec.belief_model(ep.belief.cells)
        found = column_positions(column, points, ep.base.speed, np.arange(steps + 1, dtype=np.float64) * float(dt),
                                 move_min_separation(positions, ep.ranges), model)  # fmt: skip
        if isinstance(found, NoColumn):
            return found
        times, ahead = found
        if len(times) < 2:
            return NoColumn("less than a physics step of road is left")
        full = np.repeat(np.asarray(positions, dtype=np.float64)[None], len(times), axis=0)
        full[:, alive] = ahead
        radius = ep.scenario.pack.radius
        size = (ep.setup.world.width - radius, ep.setup.world.height - radius)
        if np.any(full < radius) or np.any(full > size):
            return NoColumn("the road runs closer to the map's edge than a robot's radius")
        blocked = self.blocked_robot(full[1:])
        if blocked is not None:
            point = ahead[-1, int(np.flatnonzero(alive == blocked)[0])]
            return NoColumn(f"r{blocked}'s footprint meets a known obstacle on the road "
                            f"toward ({point[0]:.0f}, {point[1]:.0f})")  # fmt: skip
        return Trajectory(times, full)

    def wait_for_corner(self, sim_time: float) -> bool:
        """Hold the pack while the base rounds a corner just ahead (``Network.corner_wait``)."""
        ep = self.episode
        wait = ep.network.corner_wait(sim_time, ep.physics.positions, ep.beat, ep.ranges.transit_range,
                                      ep.physics.dt, CORNER_WAIT_FRACTION)  # fmt: skip
        if wait is not None:
            self.execute(wait)
        return wait is not None

