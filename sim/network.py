"""The network around the pack in one episode: the base, failed robots, R_c, scripted events.

The run loop owns one :class:`Network`. It says which vertices the monitor checks at
every physics step (the working robots, then the base), which external nodes the planner
is handed, which scripted events are due, and it keeps the *reconnect windows*: from an
event that leaves the network split to the first physics step at which it is whole
again (``sim/events.py``). While a window is open the monitor counts a split step as
``disconnected_by_event_steps``, never as a connectivity violation.

**Fixed-base baseline.** ``[run] planner = "fixed-base"`` without a ``[base]`` table is a
base of speed 0 at the pack's start centroid (the baseline's own base): the loop then
knows it, so the monitor counts links through it and trajopt constrains the links to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from core.grid import cells_of, disc_offsets
from core.nodes import ExternalNode
from core.polyline import arc_lengths
from core.types import Point2D, Points2D
from planner.belief import OCCUPIED, BeliefMap
from planner.interface import PackPlan
from sim.base import BaseClock, BaseConfig
from sim.events import EventConfig
from sim.scenario import Scenario
from trajopt import NodeMotion, Trajectory

CORNER_SLACK = 1e-6
"""A schedule corner closer than this is taken as passed [s]."""


@dataclass
class Window:
    """One scripted event and how long the network it split took to rejoin.

    Attributes:
        event: the event's label.
        at: sim time it fired [s].
        closed: sim time the network was whole again, None while it is split [s];
            ``at`` itself when the event did not split it.
    """

    event: str
    at: float
    closed: float | None = None

    @property
    def time_to_reconnect_s(self) -> float | None:
        """Seconds from the event to the first step at which the network was whole, or None."""
        return None if self.closed is None else self.closed - self.at


def base_config(scenario: Scenario, starts: Points2D) -> BaseConfig:
    """The scenario's base, or the fixed-base baseline's base (speed 0 at the start centroid)."""
    if scenario.base.present or scenario.run.planner != "fixed-base":
        return scenario.base
    centroid = np.asarray(starts, dtype=np.float64).mean(axis=0)
    return BaseConfig(route=((float(centroid[0]), float(centroid[1])),), speed=0.0)


@dataclass
class Network:
    """The episode's network state (module docstring).

    Attributes:
        base: the base's configuration (``BaseConfig.present`` False: none).
        comm_range: R_c now [map units].
        working: ``(N,)`` True for every robot whose radio works.
        windows: one per scripted event fired, in order.
    """

    base: BaseConfig
    comm_range: float
    working: npt.NDArray[np.bool_]
    events: tuple[EventConfig, ...] = ()
    windows: list[Window] = field(default_factory=list)
    clock: BaseClock | None = field(init=False)
    _pending: list[EventConfig] = field(init=False)

    def __post_init__(self) -> None:
        self.clock = BaseClock(self.base) if self.base.present else None
        self._pending = list(self.events)

    @property
    def has_base(self) -> bool:
        """True when the network has a base station."""
        return self.clock is not None

    @property
    def split(self) -> bool:
        """True while a reconnect window is open."""
        return any(window.closed is None for window in self.windows)

    def base_at(self, sim_time: float) -> Point2D | None:
        """``(2,)`` where the base is at ``sim_time``, or None without a base [map units]."""
        return None if self.clock is None else self.clock.position(sim_time)

    def vertices(self, positions: Points2D, sim_time: float) -> Points2D:
        """``(V, 2)`` the network's vertices: the working robots, then the base [map units]."""
        alive = np.asarray(positions, dtype=np.float64)[self.working]
        base = self.base_at(sim_time)
        return alive if base is None else np.vstack([alive, base[None]])

    def vertex_robots(self) -> npt.NDArray[np.intp]:
        """``(W,)`` the robot index of each working-robot vertex."""
        return np.flatnonzero(self.working)

    # ---- the planner's view ----
    def horizon(self, sim_time: float, beat: float) -> float:
        """How long the coming move may last: ``beat``, cut at the base's next schedule corner [s]."""
        if self.clock is None or self.clock.stopped or self.clock.config.speed == 0:
            return beat
        return min(beat, max(self._next_corner(sim_time) - sim_time, 0.0))

    def _next_corner(self, sim_time: float) -> float:
        """Sim time of the base's next change of velocity (a waypoint, its start, its end) [s]."""
        assert self.clock is not None
        config = self.clock.config
        driven = self.clock.driven(sim_time)
        points = np.asarray(config.route + ((config.route[0],) if config.loop else ()), dtype=np.float64)
        legs = np.linalg.norm(np.diff(points, axis=0), axis=1)
        corners = config.start_time + np.concatenate([[0.0], np.cumsum(legs)]) / config.speed
        if config.loop:
            period = corners[-1] - config.start_time
            if driven > config.start_time and period > 0:
                laps = np.floor((driven - config.start_time) / period)
                corners = np.concatenate([corners + laps * period, corners + (laps + 1) * period])
        ahead = corners[corners > driven + CORNER_SLACK]
        return sim_time + (float(ahead[0]) - driven if len(ahead) else np.inf)

    def base_road(self, sim_time: float, duration: float) -> tuple[Points2D, float] | None:
        """The ``(K, 2)`` route the base drives from ``sim_time`` for ``duration`` seconds (its
        corners included, cut where a route without ``loop`` ends) and how long it drives it [s];
        None when the base is not driving now (none, fixed, stopped, not started, at its end)."""
        clock = self.clock
        if clock is None or clock.stopped or self.base.speed == 0 or len(self.base.route) == 1:
            return None
        config = self.base
        driven = clock.driven(sim_time)
        if driven < config.start_time:
            return None
        points = np.asarray(config.route + ((config.route[0],) if config.loop else ()), dtype=np.float64)
        cumulative = arc_lengths(points)
        period = float(cumulative[-1])
        start = config.speed * (driven - config.start_time)
        end = start + config.speed * duration
        if config.loop:  # unroll the laps the drive covers
            laps = int(np.floor(end / period)) + 1
            points = np.vstack([points[:1]] + [points[1:]] * laps)
            cumulative = arc_lengths(points)
        else:
            end = min(end, period)
        if end - start <= CORNER_SLACK * config.speed:
            return None
        inside = (cumulative > start) & (cumulative < end)
        ends = [np.array([np.interp(arc, cumulative, points[:, 0]), np.interp(arc, cumulative, points[:, 1])])
                for arc in (start, end)]  # fmt: skip
        road = np.vstack([ends[0][None], points[inside], ends[1][None]])
        return road, (end - start) / config.speed

    def nodes(self, sim_time: float, beat: float) -> tuple[ExternalNode, ...]:
        """The external nodes for the planner at ``sim_time``, with the move's horizon."""
        if self.clock is None:
            return ()
        return (replace(self.clock.node(sim_time), horizon=self.horizon(sim_time, beat)),)

    def node_motion(
        self, sim_time: float, beat: float, robot_edges: npt.NDArray[np.int64], transit_range: float,
        positions: Points2D, targets: Points2D,
    ) -> NodeMotion | None:  # fmt: skip
        """The base's motion over the coming move for trajopt, with the ``(F, 2)`` (robot, node)
        links to it (``_base_links``: the plan's, if it holds now), held within
        ``transit_range`` (or as long as one already is at the robots' ``positions``:
        tracking error); ``targets`` are where the plan sends the robots; None without a base."""
        if self.clock is None:
            return None
        horizon = self.horizon(sim_time, beat)
        here = self.clock.position(sim_time)
        if self.clock.stopped or self.clock.config.speed == 0 or not np.isfinite(horizon) or horizon <= 0:
            velocity = np.zeros(2)
            horizon = np.inf if self.clock.stopped or self.clock.config.speed == 0 else horizon
        else:
            velocity = (self.clock.position(sim_time + horizon) - here) / horizon
        edges = self._base_links(robot_edges, positions, here, self.clock.position(sim_time + horizon)
                                 if np.isfinite(horizon) else here, transit_range, targets)  # fmt: skip
        at_start = np.linalg.norm(np.asarray(positions)[edges[:, 0]] - here, axis=1).max(initial=0.0)
        limit = max(transit_range, float(at_start) + 1e-6)
        # a moving base: a move lasts a quarter beat at least, so the pack's clock keeps pace with it
        least = min(float(horizon), beat / 4) if np.any(velocity != 0) else 0.0
        return NodeMotion(here[None], velocity[None], edges, float(horizon), limit, least)

    def _base_links(
        self, planned: npt.NDArray[np.int64], positions: Points2D, here: Point2D, there: Point2D,
        transit_range: float, targets: Points2D,
    ) -> npt.NDArray[np.int64]:  # fmt: skip
        """The (robot, base) links trajopt holds: links that hold *now*, so that with the
        pack's own tree they span the network at the start, and so at every instant.

        **Why the network stays connected.** The plan's robot links are links of the graph
        of where the robots are now (``planner.graph.spanning_tree``), and so are its links
        to the base: the pack planner's round has the base where it is now and only its
        *target* where it will be (``planner.round.Round.node_targets``). Together they
        span the robots and the base; trajopt holds every one of them within the transit
        range at every instant of the move (``trajopt.NodeMotion``), so the network is
        connected throughout. These are the links held whenever each is within R_c now.
        Otherwise (a plan given from outside): every working robot within
        ``transit_range`` of the base now whose target is within it of the base at the
        horizon; if none, the plan's robot if within reach now, else every robot within
        reach now (trajopt cuts a move short before one of them breaks); with none within
        reach, the nearest, held as long as it is.
        """
        working = self.vertex_robots()
        planned = planned.reshape(-1, 2)[:, 0]
        if len(planned) and np.all(np.linalg.norm(np.asarray(positions)[planned] - here, axis=1) <= self.comm_range):
            return np.column_stack([planned, np.zeros(len(planned), dtype=np.int64)]).astype(np.int64)
        start = np.linalg.norm(np.asarray(positions)[working] - here, axis=1)
        end = np.linalg.norm(np.asarray(targets)[working] - there, axis=1)
        near = working[start <= transit_range]
        keepers = working[(start <= transit_range) & (end <= transit_range)]
        own = [robot for robot in planned.tolist() if robot in near]
        chosen = keepers if len(keepers) else (np.array(own) if own else near)
        if len(chosen) == 0:
            chosen = working[np.argmin(start)][None]
        return np.column_stack([chosen, np.zeros(len(chosen), dtype=np.int64)]).astype(np.int64)

    # ---- events ----
    def due(self, sim_time: float, iteration: int | None) -> list[EventConfig]:
        """Pop the events due by ``sim_time`` (and, when given, at ``iteration``), in file order."""
        if not self._pending:  # every physics step asks
            return []
        due = [
            (event.at is not None and event.at <= sim_time + 1e-9)
            or (iteration is not None and event.at_iteration is not None and event.at_iteration <= iteration)
            for event in self._pending
        ]
        ready = [event for event, now in zip(self._pending, due, strict=True) if now]
        self._pending = [event for event, now in zip(self._pending, due, strict=True) if not now]
        return ready

    def observe(self, margin: float, sim_time: float) -> bool:
        """Close the open windows once the network is whole (``margin >= 0``); True when the
        step is excused (split while a window is open)."""
        if margin >= 0:
            for window in self.windows:
                if window.closed is None:
                    window.closed = sim_time
            return False
        return self.split

    def base_moving(self, sim_time: float) -> bool:
        """True when the base will still move after ``sim_time`` (a held pack then loses it)."""
        clock = self.clock
        return clock is not None and not clock.stopped and self.base.speed > 0 and bool(
            np.isfinite(self.horizon(sim_time, np.inf)))

    # ---- the run loop's view ----
    def full_plan(
        self, plan: PackPlan, positions: Points2D, sim_time: float, beat: float, transit_range: float
    ) -> tuple[PackPlan, NodeMotion | None]:
        """``plan`` of the working robots as a plan of every robot at ``positions`` (a failed one
        stays), and the base's motion with the links to it (``node_motion``); None without a base."""
        alive = self.vertex_robots()
        count = len(positions)
        external = np.asarray(plan.external_edges, dtype=np.int64).reshape(-1, 2)
        if len(alive) != count:
            targets, paths = np.array(positions, dtype=np.float64), [point[None].copy() for point in positions]
            targets[alive] = plan.targets
            for index, robot in enumerate(alive):
                paths[robot] = plan.paths[index]
            plan = replace(plan, targets=targets, paths=paths, tree_edges=alive[plan.tree_edges])
        if not self.has_base:
            return plan, None
        robot_side = np.where(external[:, 0] < len(alive), external[:, 0], external[:, 1])
        node_side = np.where(external[:, 0] < len(alive), external[:, 1], external[:, 0]) - len(alive)
        links = np.column_stack([alive[robot_side], node_side]).astype(np.int64)
        return plan, self.node_motion(sim_time, beat, links, transit_range, positions, plan.targets)

    def corner_wait(
        self, sim_time: float, positions: Points2D, beat: float, transit_range: float, dt: float, fraction: float
    ) -> Trajectory | None:
        """The pack held while the base rounds a corner of its route less than ``fraction`` of a
        ``beat`` ahead, if a link to it holds meanwhile; None when there is no such corner or
        no such link.

        A move lasts no longer than the base drives straight (``NodeMotion.horizon``), so
        just before a corner the moves would be too short to go anywhere. The base drives
        straight to the corner, so the distance of each held robot to it is convex in time:
        a robot within ``transit_range`` of the base now and just past the corner is within
        it throughout.
        """
        horizon = self.horizon(sim_time, beat)
        if not self.base_moving(sim_time) or horizon >= fraction * beat:
            return None
        steps = int(np.ceil(horizon / dt - 1e-9)) + 1  # to just past the corner
        here, there = self.base_at(sim_time), self.base_at(sim_time + steps * dt)
        assert here is not None and there is not None
        alive = np.asarray(positions, dtype=np.float64)[self.working]
        keeps = (np.linalg.norm(alive - here, axis=1) <= transit_range) & (
            np.linalg.norm(alive - there, axis=1) <= transit_range)
        if not keeps.any():
            return None
        return Trajectory(np.array([0.0, steps * dt]), np.stack([positions, positions]))


def mark_wreck(belief: BeliefMap, centre: Point2D, radius: float) -> None:
    """A failed robot at ``centre`` is an obstacle now: the pack knows where it stood, so its
    footprint goes into ``belief`` as occupied (a scan never turns an occupied cell free again)."""
    rows, cols = cells_of(np.asarray(centre) + disc_offsets(radius), belief.cells.shape)
    belief.cells[rows, cols] = OCCUPIED
    belief.cells_changed()
