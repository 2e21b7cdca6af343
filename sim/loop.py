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
(``planner.spec.physical_margins``) and no link ever exceeds R_c; an R_c below the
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
margins also cover ``2 * base speed * dt``. When no timing of a move keeps up, the pack escorts
the base (``Tracker.escort``: every distance kept) or follows it in a column on its road
(``Tracker.column``, ``planner/column.py``: every link within its path gap at every instant);
when neither exists and no motion keeps the link, the run ends with that reason (and why there
is no column) before it breaks. Scripted events (``sim/events.py``) fire between
physics steps; a split they cause is counted apart (``disconnected_by_event_steps``).

**Parts.** The Episode owns a :class:`sim.tracking.Tracker`, which times, checks and tracks
each move (steps 4-6), and a :class:`sim.faults.Faults`, which applies the scripted events
and rebuilds the ranges and the planner they change.
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable

import numpy as np

import planner.baselines  # noqa: F401  (registers population, frontier, fixed-base)
from core.comm import make_comm_model
from core.log import get_logger
from core.nodes import ExternalNode
from core.types import Points2D
from planner.belief import BeliefMap
from planner.interface import PackPlan, make_planner
from planner.spec import PackSpec, Ranges, physical_margins
from sim.base import add_base_body
from sim.coverage import Coverage
from sim.faults import Faults
from sim.guard import (
    TRACKING_SPEED_FRACTION,
)
from sim.metrics import ExplorationMetrics
from sim.monitor import ConnectivityMonitor
from sim.network import Network, base_config
from sim.physics import Physics
from sim.record import Recorder
from sim.scenario import ScenarioError
from sim.sensing import Lidar
from sim.setup import Setup
from sim.step import Progress, Step
from sim.summary import COVERAGE_LEVELS, SWATH_LEVEL, Summary, comm_summary, swath_bound
from sim.tracking import Tracker
from sim.validate import check_scenario, halt_slack
from trajopt import MotionPlan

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
        spec = PackSpec(scenario.comm.range, scenario.sensing.range, pack.radius, scenario.comm.model)
        self.planner_config = physical_margins(scenario.planner, spec, halt_slack(scenario))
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
        self.faults = Faults(self, seed)
        self.tracker = Tracker(self)
        if self.network.comm_range != self.spec.comm_range:  # a comm_range event of the last episode
            self.faults.rebuild_ranges(scenario.comm.range)
        self._following = False
        self._stuck = 0  # rounds in a row in which the pack could not move
        self.lidar = Lidar(self.physics.space, scenario.sensing.range, scenario.sensing.ray_count)
        self.belief = BeliefMap.empty(setup.world.width, setup.world.height)
        self.coverage = Coverage(setup.world, setup.starts)
        self.metrics = ExplorationMetrics(pack.count, setup.world.width, setup.world.height, self.coverage.reachable)
        try:
            self.planner = make_planner(self.planner_name, self.planner_config, self.spec,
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
        self.travelled = np.zeros(pack.count)
        """``(N,)`` how far each robot has moved in this episode [map units]."""
        self._mode: str | None = None
        self._seed = seed
        self._began = time.perf_counter()
        self.iteration = 0
        """The iteration last sensed."""
        self.done = False
        self._used = False  # reset() builds afresh once this episode has begun

    @property
    def planner_name(self) -> str:
        """The planner to build: ``fixed-base`` is the pack planner with the run's base of speed 0."""
        run = self.scenario.run
        return "pack" if run.planner == "fixed-base" and self.base.present else run.planner

    # ---- sensing and bookkeeping ----
    def sense(self, positions: Points2D) -> None:
        """Scan from ``positions`` into the belief map and the exploration metrics."""
        scan = self.lidar.scan(positions)
        self.belief.apply_scan(scan)
        self.metrics.apply_scan(scan)

    def log_event(self, text: str, level: str = "INFO") -> None:
        """Say ``text`` in the run's log and the recording's event log at ``level`` (INFO, WARN, ERROR)."""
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

    def _note_following(self, plan: PackPlan) -> None:
        """Say in the event log when the pack starts or stops following the base (a plan rooted at it)."""
        following = plan.start_robot is None and any(not node.fixed for node in self.external_nodes)
        if following != self._following:
            self._following = following
            self.log_event("the pack follows the base" if following else "the pack explores again")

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
            self.recorder.physics_step(0, 0.0, positions, self.tracker.vertex_links(vertices),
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
                self.faults.fire(event, sim_time)
            if self.tracker.wait_for_corner(sim_time):
                sim_time = self.physics.steps * self.physics.dt
            self.external_nodes = self.network.nodes(sim_time, self.beat)
            if plan is None:
                alive = self.network.vertex_robots()
                plan = self.planner.plan(self.belief, self.physics.positions[alive], self.external_nodes)
                if plan.mode != self._mode:
                    self.log_event(f"iteration {self.iteration}: mode {self._mode} -> {plan.mode}")
                    self._mode = plan.mode
                if plan.termination is not None:
                    self._finish(plan.termination)
                    return Step(self.iteration, self.summary.coverage_final, True, plan.termination, plan)
            self._log_plan(self.iteration, self.summary.coverage_final, plan)
            self._note_following(plan)
            motion = self.tracker.move(plan)
            self._stuck = 0 if motion.trajectory.duration > 0 else self._stuck + 1
            self.iteration += 1
            if self.tracker.base_lost or (self._stuck >= BASE_STUCK_ROUNDS and self.network.base_moving(sim_time)):
                why = "" if self.tracker.no_column is None else f" (no column on its road: {self.tracker.no_column})"
                self._finish(f"the pack cannot keep up with the base: no motion found that keeps the link after "
                             f"t = {sim_time:.1f} s{why}")  # fmt: skip
                return Step(self.iteration, self.summary.coverage_final, True, self.summary.termination, plan, motion)
            return self._observe(plan, motion)
        except KeyboardInterrupt:
            if not self.done:
                self._finish("interrupted")
            raise

    def _observe(self, plan: PackPlan | None, motion: MotionPlan | None) -> Step:
        """Steps 1-2 of an iteration: sense where the robots stand, note the coverage, end if due."""
        iteration, summary, run = self.iteration, self.summary, self.scenario.run
        self.sense(self.physics.positions)
        coverage = self._note_coverage(iteration)
        summary.iterations = iteration
        summary.coverage_final = coverage
        if self.recorder is not None:
            self.recorder.iteration(iteration, self.belief, coverage)
            self.recorder.flush()
        if self.on_progress is not None:
            self.on_progress(Progress(iteration, coverage, self.physics.steps * self.physics.dt))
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
        self.log_event(f"end: {termination} at iteration {summary.iterations}, coverage {summary.coverage_final:.3f}")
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
        summary.nlp.median_ms = statistics.median(self.tracker.nlp_ms) if self.tracker.nlp_ms else None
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
