"""The episode loop: sense, plan, time the motion, track it in physics, repeat.

One *iteration* is one planning round (the paper's "time step"):

1. sense from where the robots stand and update the belief map;
2. stop if the coverage target is reached;
3. plan (the planner sees the belief map and the positions only);
4. time the motion with ``trajopt.plan_motion`` and check it with
   ``trajopt.check_trajectory`` before executing it;
5. track the trajectory in pymunk on one clock: every control step each robot is
   commanded the velocity that would put it on ``p_i(t + dt)``; the lidar scans
   every ``sensing.every`` steps on the way;
6. at every physics step the connectivity monitor checks the *real* positions.

**Execution guard.** When a robot ends a step more than ``deviation_limit`` (delta)
from where its trajectory says it should be (an obstacle just seen, a push), or a
scan on the way shows a path running into an obstacle, all robots are commanded to
stop on the same step and the planner replans from where they stand.

**Link budget.** The planner places targets with every tree link within
``R_c (1 - margin)``, and admits only moves whose synchronous schedule keeps each
link within the *transit range* ``R_c (1 - transit_margin)``; the trajectory
optimiser holds links within the transit range throughout. A robot is at most
``delta + max_speed * dt`` off its trajectory when the guard stops it, so the
margins are raised where needed to ``2 (delta + max_speed * dt) <= transit_margin * R_c``
(``planner.config.physical_margins``) and no link ever exceeds R_c; an R_c below the
physical minimum is refused when the episode is built.

Trajectories are timed for ``TRACKING_SPEED_FRACTION * max_speed`` so the tracker
has speed in hand to correct small errors without hitting the physics speed cap
(``sim/guard.py`` holds the guard's constants and each move's bounds).

**Stepping.** :meth:`Episode.reset` senses from the starts (iteration 0) and
:meth:`Episode.step` runs one iteration: steps 3-6 with the scenario's planner, or with a
plan given by the caller (a learning environment's shielded action), then step 1-2 of
the next iteration. :meth:`Episode.run` is ``reset`` followed by ``step`` until done.

**The network** (``sim/network.py``, issue #16): the monitor checks the working robots
and the base; the planner is handed the base as an external node on its schedule, and
trajopt holds every tree link to it at every instant of the move (``trajopt.NodeMotion``),
so the pack plus the base is connected at every physics step (the argument:
``Network._base_links``). A halt costs one step in which the base drives on, so the
margins also cover ``2 * base speed * dt``. When a move cannot keep up, the pack escorts
the base (``_escort``: every distance kept); when no motion keeps the link, the run ends
with that reason before it breaks. Scripted events (``sim/events.py``) fire between
physics steps; a split they cause is counted apart (``disconnected_by_event_steps``).
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

import planner.baselines  # noqa: F401  (registers population, frontier, fixed-base)
from core.comm import make_comm_model, pair_distances
from core.log import get_logger
from core.nodes import ExternalNode
from core.types import Points2D
from planner.belief import BeliefMap
from planner.config import PackSpec, Ranges, physical_margins
from planner.interface import PackPlan, make_planner
from sim import interrupt
from sim.base import add_base_body
from sim.connectivity import bottleneck_edge
from sim.coverage import Coverage
from sim.events import EventConfig
from sim.guard import (
    FOOTPRINT_SLACK,
    LOOKAHEAD_STEPS,
    TRACKING_SPEED_FRACTION,
    blocked_robot,
    disc_offsets,
    move_min_separation,
    move_transit_range,
)
from sim.metrics import ExplorationMetrics
from sim.monitor import ConnectivityMonitor
from sim.network import Network, Window, base_config, mark_wreck
from sim.physics import Physics
from sim.record import Recorder
from sim.scenario import ScenarioError
from sim.sensing import Lidar
from sim.setup import Setup
from sim.step import Progress, Step
from sim.summary import COVERAGE_LEVELS, SWATH_LEVEL, Summary, comm_summary, swath_bound
from sim.validate import check_scenario
from trajopt import MotionPlan, NodeMotion, Trajectory, check_trajectory, plan_motion

__all__ = ["Disturbance", "Episode", "Progress", "Step"]

log = get_logger(__name__)

EVENT_LOG_LEVELS = {"INFO": logging.INFO, "WARN": logging.INFO, "ERROR": logging.WARNING}
"""The log level of each recording event level: a halt or a fallback ("WARN") is the guard or
trajopt doing its job, so INFO; a trajectory the checker rejects ("ERROR") should never happen."""


BASE_STUCK_ROUNDS = 10
"""Rounds in a row without any motion, with the base still driving, after which the link to the
base is declared impossible (the base would otherwise leave a pack that can only hold). It is
declared at once when the only motion left is shorter than a physics step and holding still
would split the network within one: then no motion keeps the link, and the run says so
instead of breaking it."""

CORNER_WAIT_FRACTION = 0.25
"""The pack waits for the base to round a corner that is less than this fraction of a beat ahead."""

Disturbance = Callable[[int, Physics], None]
"""Called before every physics step with the step number; tests use it to push robots."""


class Episode:
    """One exploration run of ``setup``: :meth:`run`, or :meth:`reset` then :meth:`step` until done.

    Args:
        setup: the prepared scenario.
        recorder: where to stream the recording; None for no recording.
        on_progress: called after every iteration.
        disturbance: called before every physics step (tests).
    """

    def __init__(
        self,
        setup: Setup,
        recorder: Recorder | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        disturbance: Disturbance | None = None,
    ) -> None:
        scenario = setup.scenario
        self.setup = setup
        self.scenario = scenario
        self.recorder = recorder
        self.on_progress = on_progress
        self.disturbance = disturbance
        run, pack = scenario.run, scenario.pack
        check_scenario(scenario, "scenario")  # parsing checked it; a Scenario built in code may not be
        self.base = base_config(scenario, setup.starts)
        # a halt stops the robots for a step while the base drives on
        halt_slack = 2 * (run.deviation_limit + (pack.max_speed + self.base.speed) * run.physics_dt)
        spec = PackSpec(scenario.comm.range, scenario.sensing.range, pack.radius, scenario.comm.model)
        self.planner_config = physical_margins(scenario.planner, spec, halt_slack)
        self.ranges = Ranges.of(self.planner_config, spec)
        # the ground truth judges links among the true obstacles (the disc ignores them), with
        # [comm] monitor_model when the pack is planned with one model and judged by another
        comm = scenario.comm
        self.comm_model = make_comm_model(comm.monitored, comm.range, setup.world.obstacle_union, comm.radio)
        self.spec = spec
        self.external_nodes: tuple[ExternalNode, ...] = ()
        """The network's nodes outside the pack at the last ``plan`` call: the base, if any."""
        self.beat = 2 * self.ranges.step_radius / (TRACKING_SPEED_FRACTION * pack.max_speed)
        """The longest a move with a moving base may last [s]: a hop and a link's worth of travel."""
        self._footprint = disc_offsets(pack.radius + FOOTPRINT_SLACK)
        self._build(run.seed)

    def _build(self, seed: int) -> None:
        """Fresh per-episode state: physics at the starts, an empty belief, a planner seeded with ``seed``."""
        setup, scenario = self.setup, self.scenario
        run, pack = scenario.run, scenario.pack
        self.physics = Physics(setup.world, setup.starts, pack.radius, pack.max_speed, run.physics_dt,
                               run.physics_substeps)  # fmt: skip
        self.network = Network(self.base, scenario.comm.range, np.ones(pack.count, dtype=bool), scenario.events)
        if self.network.clock is not None:
            self.physics.base = add_base_body(self.physics.space, self.base, self.network.clock.position(0.0))
        if self.network.comm_range != self.spec.comm_range:  # a comm_range event of the last episode
            self._rebuild_ranges(scenario.comm.range)
        self._rebuilds = 0
        self._following = False
        self._stuck = 0  # rounds in a row in which the pack could not move
        self._base_lost = False  # no motion keeps the base: the run ends
        self.lidar = Lidar(self.physics.space, scenario.sensing.range, scenario.sensing.ray_count)
        self.belief = BeliefMap.empty(setup.world.width, setup.world.height)
        self.coverage = Coverage(setup.world, setup.starts)
        self.metrics = ExplorationMetrics(pack.count, setup.world.width, setup.world.height, self.coverage.reachable)
        try:
            self.planner = make_planner(self._planner_name, self.planner_config, self.spec,
                                        np.random.default_rng(seed))  # fmt: skip
        except ValueError as error:
            raise ScenarioError(f"[run] planner = {run.planner!r}: {error}") from None
        self.monitor = ConnectivityMonitor(self.comm_model)
        self.summary = Summary(
            scenario=scenario.name, planner=run.planner, robots=pack.count, rc=scenario.comm.range,
            rs=scenario.sensing.range, robot_radius=pack.radius, seed=seed,
            path_length_per_robot=[0.0] * pack.count,
        )  # fmt: skip
        comm = scenario.comm
        self.summary.comm_model = comm_summary(comm.model, comm.monitored, self.comm_model.margin_unit, comm.radio)
        self.summary.swath_bound_s = swath_bound(
            self.coverage.total, pack.count, scenario.comm.range, scenario.sensing.range, pack.max_speed
        )
        self._nlp_ms: list[float] = []
        self.travelled = np.zeros(pack.count)
        """``(N,)`` how far each robot has moved in this episode [map units]."""
        self._mode: str | None = None
        self._previous_motion: MotionPlan | None = None
        self._seed = seed
        self._began = time.perf_counter()
        self.iteration = 0
        """The iteration last sensed."""
        self.done = False
        self._used = False  # reset() builds afresh once this episode has begun

    @property
    def _planner_name(self) -> str:
        """The planner to build: ``fixed-base`` is the pack planner with the run's base of speed 0."""
        run = self.scenario.run
        return "pack" if run.planner == "fixed-base" and self.base.present else run.planner

    # ---- sensing and bookkeeping ----
    def _sense(self, positions: Points2D) -> None:
        scan = self.lidar.scan(positions)
        self.belief.apply_scan(scan)
        self.metrics.apply_scan(scan)

    def _physics_step(self, velocities: Points2D, previous: Points2D) -> Points2D:
        if interrupt.requested():
            raise KeyboardInterrupt
        step = self.physics.steps
        if self.disturbance is not None:
            self.disturbance(step, self.physics)
        network = self.network
        if not network.working.all():  # a failed robot stands still
            velocities = np.where(network.working[:, None], velocities, 0.0)
        positions = self.physics.step(velocities, network.base_at((step + 1) * self.physics.dt))
        travelled = np.linalg.norm(positions - previous, axis=1)
        self.travelled += travelled
        sim_time = self.physics.steps * self.physics.dt
        vertices = network.vertices(positions, sim_time)
        distances = pair_distances(vertices)
        margin = self.monitor.observe(vertices, distances, excused=network.split)
        network.observe(margin, sim_time)
        if self.recorder is not None:
            self.recorder.physics_step(self.physics.steps, sim_time, positions,
                                       self._vertex_links(vertices, distances), margin,
                                       network.base_at(sim_time))  # fmt: skip
        if self.physics.steps % self.scenario.sensing.every == 0:
            self._sense(positions)
        for event in network.due(sim_time, None):
            self._fire(event, sim_time)
        return positions

    def _vertex_links(self, vertices: Points2D, distances: np.ndarray | None = None) -> np.ndarray:
        """The linked pairs of the network's ``vertices``, as robot indices (the base is index N)."""
        index = np.append(self.network.vertex_robots(), len(self.physics.bodies))
        return index[self.comm_model.links(vertices, distances)]

    # ---- scripted events ----
    def _fire(self, event: EventConfig, sim_time: float) -> None:
        """Apply one scripted event, open its reconnect window, and say so in the event log."""
        network = self.network
        if event.kind == "robot_failure":
            assert event.robot is not None
            network.working[event.robot] = False
            mark_wreck(self.belief, self.physics.positions[event.robot], self.scenario.pack.radius)
        elif event.kind == "comm_range":
            assert event.range is not None
            network.comm_range = event.range
        elif event.kind == "robot_join":
            assert event.position is not None
            self._join(np.asarray(event.position, dtype=np.float64))
        elif event.kind == "base_stop" and network.clock is not None:
            network.clock.stop(sim_time)
        elif event.kind == "base_resume" and network.clock is not None:
            network.clock.resume(sim_time)
        if event.kind in ("robot_failure", "comm_range", "robot_join"):
            self._rebuild_ranges(network.comm_range)
            self._rebuild_planner()
        vertices = network.vertices(self.physics.positions, sim_time)
        whole = self.monitor.model.margin_of(bottleneck_edge(vertices, self.monitor.model.pair_costs(vertices))) >= 0
        network.windows.append(Window(event.label, sim_time, sim_time if whole else None))
        self._event(f"event {event.label}: " + ("the network holds" if whole else "the network is split; reconnecting"),
                    "INFO" if whole else "WARN")  # fmt: skip

    def _join(self, position: Points2D) -> None:
        """A new robot at ``position``: a body in the physics, a working radio, a row in the summary
        and the recording. If it stands out of range of the pack, its window stays open until
        the reconnect move brings it in."""
        self.physics.add_robot(position)
        self.network.working = np.append(self.network.working, True)
        self.travelled = np.append(self.travelled, 0.0)
        self.metrics.add_robot()
        if self.recorder is not None:
            self.recorder.add_robot()

    def _rebuild_ranges(self, comm_range: float) -> None:
        """R_c is now ``comm_range``: the comm models, the margins and the ranges anew."""
        scenario, run, pack = self.scenario, self.scenario.run, self.scenario.pack
        halt_slack = 2 * (run.deviation_limit + (pack.max_speed + self.base.speed) * run.physics_dt)
        spec = PackSpec(comm_range, scenario.sensing.range, pack.radius, scenario.comm.model)
        try:
            self.planner_config = physical_margins(scenario.planner, spec, halt_slack)
        except ValueError as error:
            raise ScenarioError(f"[[events]] comm_range = {comm_range:g}: {error}") from None
        self.spec = spec
        self.ranges = Ranges.of(self.planner_config, spec)
        self.comm_model = make_comm_model(scenario.comm.monitored, comm_range, self.setup.world.obstacle_union,
                                          scenario.comm.radio)  # fmt: skip
        if hasattr(self, "monitor"):
            self.monitor.model = self.comm_model

    def _rebuild_planner(self) -> None:
        """A new radio range or a smaller pack: the planner starts afresh (its memory is of a
        pack that no longer exists), seeded from the run seed and the number of rebuilds so
        that a run stays deterministic."""
        self._rebuilds += 1
        rng = np.random.default_rng([self._seed, self._rebuilds])
        self.planner = make_planner(self._planner_name, self.planner_config, self.spec, rng)
        self._previous_motion = None

    def _event(self, text: str, level: str = "INFO") -> None:
        log.log(EVENT_LOG_LEVELS[level], "%s", text)
        if self.recorder is not None:
            self.recorder.event(text, level)

    def _note_coverage(self, iteration: int) -> float:
        coverage = self.coverage.of(self.belief)
        self.metrics.note(coverage, self.physics.steps * self.physics.dt, float(self.travelled.sum()))
        for level in COVERAGE_LEVELS:
            if self.summary.iterations_to_coverage[level] is None and coverage >= float(level) - 1e-12:
                self.summary.iterations_to_coverage[level] = iteration
                if float(level) == SWATH_LEVEL and self.summary.swath_bound_s > 0:
                    sim_time = self.physics.steps * self.physics.dt
                    self.summary.swath_ratio = sim_time / self.summary.swath_bound_s
        return coverage

    # ---- execution ----
    def _halt(self, positions: Points2D, reason: str) -> None:
        """Stop every robot on the same physics step."""
        self._physics_step(np.zeros_like(positions), positions)
        self.summary.halts += 1
        self._event(f"halt: {reason}; replanning", "WARN")

    def _blocked_robot(self, ahead: np.ndarray) -> int | None:
        """The first working robot whose ``(K, N, 2)`` upcoming positions run into a known obstacle
        (a failed robot stands in its own wreck)."""
        alive = self.network.vertex_robots()
        blocked = blocked_robot(ahead[:, alive], self._footprint, self.belief)
        return None if blocked is None else int(alive[blocked])

    def _execute(self, trajectory: Trajectory) -> bool:
        """Track ``trajectory`` in physics; return False if the guard halted the pack.

        Two guards stop the whole pack on one step: a robot more than
        ``deviation_limit`` off its trajectory, and a path that a scan on the way
        shows running into an obstacle (the plan treated unknown space as free).
        """
        dt = self.physics.dt
        positions = self.physics.positions
        steps = int(np.ceil(trajectory.duration / dt - 1e-9))
        plan_ahead = trajectory.positions_at(np.minimum((np.arange(steps) + 1) * dt, trajectory.duration))
        every = self.scenario.sensing.every
        for k in range(steps):
            desired = plan_ahead[k]
            positions = self._physics_step((desired - positions) / dt, positions)
            deviation = np.linalg.norm(positions - desired, axis=1) * self.network.working
            if deviation.max() > self.scenario.run.deviation_limit:
                robot = int(np.argmax(deviation))
                self._halt(positions, f"r{robot} is {deviation[robot]:.2f} off its trajectory")
                return False
            if self.physics.steps % every == 0:
                blocked = self._blocked_robot(plan_ahead[k + 1 : k + 1 + LOOKAHEAD_STEPS])
                if blocked is not None:
                    self._halt(positions, f"r{blocked}'s path runs into an obstacle just seen")
                    return False
        return True

    def _move(self, plan: PackPlan) -> MotionPlan:
        """Time ``plan``'s paths, check the trajectory and track it (or halt); return the motion."""
        sim_time = self.physics.steps * self.physics.dt
        plan, nodes = self.network.full_plan(plan, self.physics.positions, sim_time, self.beat,
                                             self.ranges.transit_range)  # fmt: skip
        positions = self.physics.positions
        transit_range = move_transit_range(plan, positions, self.ranges)
        min_separation = move_min_separation(positions, self.ranges)
        # trajopt and the checker judge links as the planner did, on what the pack knows
        model = self.spec.belief_model(self.belief.cells)
        motion = plan_motion(
            positions, list(plan.paths), plan.tree_edges, transit_range=transit_range,
            max_speed=TRACKING_SPEED_FRACTION * self.scenario.pack.max_speed,
            min_separation=min_separation, config=self.scenario.trajopt, warm_start=self._previous_motion,
            model=model, nodes=nodes,
        )  # fmt: skip
        short = motion.trajectory.duration < self.beat / 4  # a fallback that leaves the pack standing
        if nodes is not None and nodes.moving and motion.method.startswith("fallback") and short:
            escort = self._escort(positions, nodes)
            if escort is not None:
                motion = replace(motion, trajectory=escort, method="fallback:escort")
        self._previous_motion = motion
        log.debug("trajectory: %s, T %.2f s, solved in %.1f ms", motion.method, motion.trajectory.duration,
                  motion.solve_ms)  # fmt: skip
        if interrupt.requested():  # ipopt caught the Ctrl-C and reported a failed solve
            raise KeyboardInterrupt
        nlp = self.summary.nlp
        nlp.solves += 1
        self._nlp_ms.append(motion.solve_ms)
        if self.recorder is not None:
            self.recorder.nlp_ms(motion.solve_ms)
            self.recorder.plan(plan, motion.trajectory.positions)
        if motion.failure is not None:
            nlp.failures += 1
        if motion.method.startswith("fallback"):
            nlp.fallbacks += 1
            reason = motion.failure.reason if motion.failure is not None else ""
            self._event(f"fallback {motion.method}: {reason}", "WARN")
        verdict = check_trajectory(motion.trajectory, plan.tree_edges, transit_range=transit_range,
                                   min_separation=min_separation - 1e-6, model=model,
                                   nodes=nodes)  # fmt: skip
        if not verdict.ok:
            nlp.fallbacks += 1
            dropped = "" if verdict.broken_link is None else f", comm model drops link {verdict.broken_link}"
            why = f"max edge {verdict.max_edge:.2f}{dropped}"
            self._event(f"trajectory rejected by the checker ({why}); halting", "ERROR")
            return motion
        if nodes is not None and nodes.moving and motion.trajectory.duration < self.physics.dt and self._losing_base():
            self._base_lost = True  # holding would lose the base within a step: say so, do not break the link
            return motion
        self._execute(motion.trajectory)
        return motion

    def _losing_base(self) -> bool:
        """True when the network splits within one physics step if the robots hold still."""
        sim_time = (self.physics.steps + 1) * self.physics.dt
        vertices = self.network.vertices(self.physics.positions, sim_time)
        return bool(self.comm_model.margin_of(bottleneck_edge(vertices, self.comm_model.pair_costs(vertices))) < 0)

    def _escort(self, positions: Points2D, nodes: NodeMotion) -> Trajectory | None:
        """Every working robot drives with the base for a while, or None if a known obstacle is
        in the way (or the map's edge).

        The fallback of a move that cannot keep up with a moving base, when trajopt's own
        fallback would move the pack for less than this: every robot copies the base's
        velocity, so every distance, robot to robot and robot to base, stays exactly as it
        is (the short prefix would leave the pack standing while the base drives off). It
        lasts a quarter of a beat, or to the base's next corner."""
        duration = min(nodes.horizon, self.beat / 4)
        steps = int(np.ceil(duration / self.physics.dt - 1e-9))
        if steps == 0:
            return None
        duration = steps * self.physics.dt
        velocity = nodes.velocities[0] * self.network.working[:, None]
        times = (np.arange(steps) + 1) * self.physics.dt
        ahead = positions[None] + times[:, None, None] * velocity[None]  # (K, N, 2)
        radius = self.scenario.pack.radius
        size = (self.setup.world.width - radius, self.setup.world.height - radius)
        if np.any(ahead < radius) or np.any(ahead > size) or self._blocked_robot(ahead) is not None:
            return None
        return Trajectory(np.array([0.0, duration]), np.stack([positions, positions + duration * velocity]))

    def _wait_for_corner(self, sim_time: float) -> bool:
        """Hold the pack while the base rounds a corner just ahead (``Network.corner_wait``)."""
        wait = self.network.corner_wait(sim_time, self.physics.positions, self.beat, self.ranges.transit_range,
                                        self.physics.dt, CORNER_WAIT_FRACTION)  # fmt: skip
        if wait is not None:
            self._execute(wait)
        return wait is not None

    def _note_following(self, plan: PackPlan) -> None:
        """Say in the event log when the pack starts or stops following the base (a plan rooted at it)."""
        following = plan.start_robot is None and any(not node.fixed for node in self.external_nodes)
        if following != self._following:
            self._following = following
            self._event("the pack follows the base" if following else "the pack explores again")

    def _log_plan(self, iteration: int, coverage: float, plan: PackPlan) -> None:
        start = f"r{plan.start_robot}" if plan.start_robot is not None else "-"
        log.info("iteration %d: coverage %.3f, mode %s, start robot %s", iteration, coverage, plan.mode, start)
        if log.isEnabledFor(logging.DEBUG):
            moving = sum(len(path) > 1 for path in plan.paths)
            goal = "-" if plan.frontier_goal is None else f"({plan.frontier_goal[0]:.1f}, {plan.frontier_goal[1]:.1f})"
            log.debug("iteration %d: %d of %d robots move; %d candidates, %d admissible; frontier goal %s",
                      iteration, moving, len(plan.paths), len(plan.candidates),
                      int(plan.candidate_admissible.sum()), goal)  # fmt: skip

    # ---- the loop ----
    def reset(self, seed: int | None = None) -> Step:
        """Start the episode afresh and sense from the starts (iteration 0).

        Args:
            seed: seeds the planner's random generator (the world is the setup's); None for
                the scenario's ``[run] seed``.

        Raises:
            RuntimeError: a second episode on a recorder (a recording holds one episode).
        """
        seed = self.scenario.run.seed if seed is None else seed
        if self._used or seed != self._seed:
            if self._used and self.recorder is not None:
                raise RuntimeError("Episode.reset: a recording holds one episode; make a new Episode")
            self._build(seed)
        self._used = True
        self._began = time.perf_counter()
        summary, run = self.summary, self.scenario.run
        positions = self.physics.positions
        log.info("episode: %s, planner %s, N=%d, R_c=%g, R_s=%g, seed %d, to coverage %g or %d iterations",
                 summary.scenario, summary.planner, summary.robots, summary.rc, summary.rs, summary.seed,
                 run.coverage_target, run.max_iterations)  # fmt: skip
        if self.recorder is not None:
            self.recorder.start(self.scenario.to_toml(), self.setup.world, len(positions))
            if self.network.has_base:
                self.recorder.base_route(np.asarray(self.base.route), self.base.loop)
            vertices = self.network.vertices(positions, 0.0)
            self.recorder.physics_step(0, 0.0, positions, self._vertex_links(vertices),
                                       self.monitor.observe(vertices), self.network.base_at(0.0))  # fmt: skip
        return self._observe(None, None)

    def step(self, plan: PackPlan | None = None) -> Step:
        """One iteration: plan (or take ``plan``), time and track the motion, sense.

        Args:
            plan: the plan to execute, over the robots and from where they stand now; None
                asks the scenario's planner. A given plan's ``tree_edges`` must span the pack:
                the trajectory stage keeps exactly those links (``trajopt.plan_motion``).

        Raises:
            RuntimeError: the episode has not been reset, or is done.
        """
        if not self._used or self.done:
            raise RuntimeError(f"Episode.step: the episode is {'done' if self.done else 'not reset'}; call reset()")
        try:
            sim_time = self.physics.steps * self.physics.dt
            for event in self.network.due(sim_time, self.iteration):
                self._fire(event, sim_time)
            if self._wait_for_corner(sim_time):
                sim_time = self.physics.steps * self.physics.dt
            self.external_nodes = self.network.nodes(sim_time, self.beat)
            if plan is None:
                alive = self.network.vertex_robots()
                plan = self.planner.plan(self.belief, self.physics.positions[alive], self.external_nodes)
                if plan.mode != self._mode:
                    self._event(f"iteration {self.iteration}: mode {self._mode} -> {plan.mode}")
                    self._mode = plan.mode
                if plan.termination is not None:
                    self._finish(plan.termination)
                    return Step(self.iteration, self.summary.coverage_final, True, plan.termination, plan)
            self._log_plan(self.iteration, self.summary.coverage_final, plan)
            self._note_following(plan)
            motion = self._move(plan)
            self._stuck = 0 if motion.trajectory.duration > 0 else self._stuck + 1
            self.iteration += 1
            if self._base_lost or (self._stuck >= BASE_STUCK_ROUNDS and self.network.base_moving(sim_time)):
                self._finish(f"the pack cannot keep up with the base: no motion found that keeps the link after "
                             f"t = {sim_time:.1f} s")  # fmt: skip
                return Step(self.iteration, self.summary.coverage_final, True, self.summary.termination, plan, motion)
            return self._observe(plan, motion)
        except KeyboardInterrupt:
            if not self.done:
                self._finish("interrupted")
            raise

    def _observe(self, plan: PackPlan | None, motion: MotionPlan | None) -> Step:
        """Steps 1-2 of an iteration: sense where the robots stand, note the coverage, end if due."""
        iteration, summary, run = self.iteration, self.summary, self.scenario.run
        self._sense(self.physics.positions)
        coverage = self._note_coverage(iteration)
        summary.iterations = iteration
        summary.coverage_final = coverage
        if self.recorder is not None:
            self.recorder.iteration(iteration, self.belief, coverage)
            self.recorder.flush()
        if self.on_progress is not None:
            self.on_progress(Progress(iteration, coverage))
        if coverage >= run.coverage_target:
            self._finish("coverage target reached")
        elif iteration == run.max_iterations:
            self._finish("max iterations")
        return Step(iteration, coverage, self.done, summary.termination if self.done else None, plan, motion)

    def _finish(self, termination: str) -> None:
        """End the episode: fill in the summary, log the end, flush the recording."""
        self.done = True
        summary = self.summary
        summary.termination = termination
        self._fill_summary()
        self._event(f"end: {termination} at iteration {summary.iterations}, coverage {summary.coverage_final:.3f}")
        if self.recorder is not None:
            self.recorder.flush()

    def _fill_summary(self) -> None:
        summary = self.summary
        summary.sim_time = self.physics.steps * self.physics.dt
        summary.path_length_per_robot = self.travelled.tolist()
        summary.path_length_total = float(self.travelled.sum())
        summary.connectivity_violations = self.monitor.violations
        if self.scenario.events:
            summary.disconnected_by_event_steps = self.monitor.excused
            summary.events = [
                {"event": window.event, "at_s": window.at, "time_to_reconnect_s": window.time_to_reconnect_s}
                for window in self.network.windows
            ]
        summary.min_link_margin = self.monitor.min_margin
        summary.collisions = self.physics.obstacle_contacts
        summary.nlp.median_ms = statistics.median(self._nlp_ms) if self._nlp_ms else None
        self.metrics.finish(summary)
        summary.wall_s = time.perf_counter() - self._began

    def run(self) -> Summary:
        """Run to the coverage target, the planner's end, or the iteration limit: ``reset`` and ``step``."""
        try:
            step = self.reset()
            while not step.done:
                step = self.step()
        except KeyboardInterrupt:
            if not self.done:
                self._finish("interrupted")
            raise
        except BaseException:
            if not self.done:  # e.g. the recording failed: the summary still says how far the run got
                self._finish("max iterations")
            raise
        return self.summary
