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
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable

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
from sim.coverage import Coverage
from sim.guard import (
    FOOTPRINT_SLACK,
    LOOKAHEAD_STEPS,
    TRACKING_SPEED_FRACTION,
    blocked_robot,
    disc_offsets,
    move_min_separation,
    move_transit_range,
)
from sim.monitor import ConnectivityMonitor
from sim.physics import Physics
from sim.record import Recorder
from sim.scenario import ScenarioError
from sim.sensing import Lidar
from sim.setup import Setup
from sim.step import Progress, Step
from sim.summary import COVERAGE_LEVELS, SWATH_LEVEL, Summary, swath_bound
from sim.validate import check_scenario
from trajopt import MotionPlan, Trajectory, check_trajectory, plan_motion

__all__ = ["Disturbance", "Episode", "Progress", "Step"]

log = get_logger(__name__)

EVENT_LOG_LEVELS = {"INFO": logging.INFO, "WARN": logging.INFO, "ERROR": logging.WARNING}
"""The log level of each recording event level: a halt or a fallback ("WARN") is the guard or
trajopt doing its job, so INFO; a trajectory the checker rejects ("ERROR") should never happen."""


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
        halt_slack = 2 * (run.deviation_limit + pack.max_speed * run.physics_dt)
        spec = PackSpec(scenario.comm.range, scenario.sensing.range, pack.radius, scenario.comm.model)
        self.planner_config = physical_margins(scenario.planner, spec, halt_slack)
        self.ranges = Ranges.of(self.planner_config, spec)
        # the ground truth judges links among the true obstacles (the disc ignores them)
        self.comm_model = make_comm_model(scenario.comm.model, scenario.comm.range, setup.world.obstacle_union)
        self.spec = spec
        self.external_nodes: tuple[ExternalNode, ...] = ()
        """The network's nodes outside the pack, passed to every ``plan`` call: none in an
        ordinary run (the moving base station of issue #16 will be one)."""
        self._footprint = disc_offsets(pack.radius + FOOTPRINT_SLACK)
        self._build(run.seed)

    def _build(self, seed: int) -> None:
        """Fresh per-episode state: physics at the starts, an empty belief, a planner seeded with ``seed``."""
        setup, scenario = self.setup, self.scenario
        run, pack = scenario.run, scenario.pack
        self.physics = Physics(setup.world, setup.starts, pack.radius, pack.max_speed, run.physics_dt,
                               run.physics_substeps)  # fmt: skip
        self.lidar = Lidar(self.physics.space, scenario.sensing.range, scenario.sensing.ray_count)
        self.belief = BeliefMap.empty(setup.world.width, setup.world.height)
        self.coverage = Coverage(setup.world, setup.starts)
        try:
            self.planner = make_planner(run.planner, self.planner_config, self.spec, np.random.default_rng(seed))
        except ValueError as error:
            raise ScenarioError(f"[run] planner = {run.planner!r}: {error}") from None
        self.monitor = ConnectivityMonitor(self.comm_model)
        self.summary = Summary(
            scenario=scenario.name, planner=run.planner, robots=pack.count, rc=scenario.comm.range,
            rs=scenario.sensing.range, robot_radius=pack.radius, seed=seed,
            path_length_per_robot=[0.0] * pack.count,
        )  # fmt: skip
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

    # ---- sensing and bookkeeping ----
    def _sense(self, positions: Points2D) -> None:
        self.belief.apply_scan(self.lidar.scan(positions))

    def _physics_step(self, velocities: Points2D, previous: Points2D) -> Points2D:
        if interrupt.requested():
            raise KeyboardInterrupt
        step = self.physics.steps
        if self.disturbance is not None:
            self.disturbance(step, self.physics)
        positions = self.physics.step(velocities)
        travelled = np.linalg.norm(positions - previous, axis=1)
        self.travelled += travelled
        distances = pair_distances(positions)
        margin = self.monitor.observe(positions, distances)
        if self.recorder is not None:
            sim_time = self.physics.steps * self.physics.dt
            self.recorder.physics_step(self.physics.steps, sim_time, positions,
                                       self.comm_model.links(positions, distances), margin)  # fmt: skip
        if self.physics.steps % self.scenario.sensing.every == 0:
            self._sense(positions)
        return positions

    def _event(self, text: str, level: str = "INFO") -> None:
        log.log(EVENT_LOG_LEVELS[level], "%s", text)
        if self.recorder is not None:
            self.recorder.event(text, level)

    def _note_coverage(self, iteration: int) -> float:
        coverage = self.coverage.of(self.belief)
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
        """The first robot whose ``(K, N, 2)`` upcoming positions run into a known obstacle."""
        return blocked_robot(ahead, self._footprint, self.belief)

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
            deviation = np.linalg.norm(positions - desired, axis=1)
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
        positions = self.physics.positions
        transit_range = move_transit_range(plan, positions, self.ranges)
        min_separation = move_min_separation(positions, self.ranges)
        motion = plan_motion(
            positions, list(plan.paths), plan.tree_edges, transit_range=transit_range,
            max_speed=TRACKING_SPEED_FRACTION * self.scenario.pack.max_speed,
            min_separation=min_separation, config=self.scenario.trajopt, warm_start=self._previous_motion,
            model=self.comm_model,
        )  # fmt: skip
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
                                   min_separation=min_separation - 1e-6, model=self.comm_model)  # fmt: skip
        if not verdict.ok:
            nlp.fallbacks += 1
            dropped = "" if verdict.broken_link is None else f", comm model drops link {verdict.broken_link}"
            why = f"max edge {verdict.max_edge:.2f}{dropped}"
            self._event(f"trajectory rejected by the checker ({why}); halting", "ERROR")
            return motion
        self._execute(motion.trajectory)
        return motion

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
            self.recorder.physics_step(0, 0.0, positions, self.comm_model.links(positions),
                                       self.monitor.observe(positions))  # fmt: skip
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
            if plan is None:
                plan = self.planner.plan(self.belief, self.physics.positions, self.external_nodes)
                if plan.mode != self._mode:
                    self._event(f"iteration {self.iteration}: mode {self._mode} -> {plan.mode}")
                    self._mode = plan.mode
                if plan.termination is not None:
                    self._finish(plan.termination)
                    return Step(self.iteration, self.summary.coverage_final, True, plan.termination, plan)
            self._log_plan(self.iteration, self.summary.coverage_final, plan)
            motion = self._move(plan)
            self.iteration += 1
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
        summary.min_link_margin = self.monitor.min_margin
        summary.collisions = self.physics.obstacle_contacts
        summary.nlp.median_ms = statistics.median(self._nlp_ms) if self._nlp_ms else None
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
