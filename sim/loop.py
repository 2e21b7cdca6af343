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
has speed in hand to correct small errors without hitting the physics speed cap.
"""

from __future__ import annotations

import logging
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import pdist

import planner.baselines  # noqa: F401  (registers population, frontier, fixed-base)
from core.comm import make_comm_model, pair_distances
from core.grid import cells_of
from core.log import get_logger
from core.nodes import ExternalNode
from core.types import Points2D
from planner.belief import OCCUPIED, BeliefMap
from planner.config import PackSpec, Ranges, physical_margins
from planner.interface import PackPlan, make_planner
from sim import interrupt
from sim.coverage import Coverage
from sim.metrics import ExplorationMetrics
from sim.monitor import ConnectivityMonitor
from sim.physics import Physics
from sim.record import Recorder
from sim.scenario import ScenarioError
from sim.sensing import Lidar
from sim.setup import Setup
from sim.summary import COVERAGE_LEVELS, SWATH_LEVEL, Summary, swath_bound
from sim.validate import check_scenario
from trajopt import MotionPlan, Trajectory, check_trajectory, plan_motion

TRACKING_SPEED_FRACTION = 0.95

LOOKAHEAD_STEPS = 12
"""How many physics steps of the upcoming trajectory the obstacle guard checks (0.6 s,
about 6 map units at full speed): far enough to stop before contact, near enough that
a robot keeps going toward an obstacle it will only reach later in the move."""

FOOTPRINT_SLACK = 0.5
"""How far beyond its radius a robot's upcoming path is checked against known obstacles [map units]."""

log = get_logger(__name__)

EVENT_LOG_LEVELS = {"INFO": logging.INFO, "WARN": logging.INFO, "ERROR": logging.WARNING}
"""The log level of each recording event level: a halt or a fallback ("WARN") is the guard or
trajopt doing its job, so INFO; a trajectory the checker rejects ("ERROR") should never happen."""


def _disc_offsets(radius: float) -> Points2D:
    """``(F, 2)`` offsets sampling a disc of ``radius`` at half-cell spacing."""
    axis = np.arange(-radius, radius + 1e-9, 0.5)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    return grid[np.linalg.norm(grid, axis=1) <= radius]


Disturbance = Callable[[int, Physics], None]
"""Called before every physics step with the step number; tests use it to push robots."""


@dataclass(frozen=True)
class Progress:
    """What the progress bar shows after each iteration."""

    iteration: int
    coverage: float


class Episode:
    """One exploration run of ``setup`` with the planner named in its scenario.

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
        self.physics = Physics(setup.world, setup.starts, pack.radius, pack.max_speed, run.physics_dt,
                               run.physics_substeps)  # fmt: skip
        self.lidar = Lidar(self.physics.space, scenario.sensing.range, scenario.sensing.ray_count)
        self.belief = BeliefMap.empty(setup.world.width, setup.world.height)
        self.coverage = Coverage(setup.world, setup.starts)
        self.metrics = ExplorationMetrics(pack.count, setup.world.width, setup.world.height, self.coverage.reachable)
        try:
            self.planner = make_planner(run.planner, self.planner_config, spec, np.random.default_rng(run.seed))
        except ValueError as error:
            raise ScenarioError(f"[run] planner = {run.planner!r}: {error}") from None
        self.external_nodes: tuple[ExternalNode, ...] = ()
        """The network's nodes outside the pack, passed to every ``plan`` call: none in an
        ordinary run (the moving base station of issue #16 will be one)."""
        self.monitor = ConnectivityMonitor(self.comm_model)
        self._footprint = _disc_offsets(pack.radius + FOOTPRINT_SLACK)
        self.summary = Summary(
            scenario=scenario.name, planner=run.planner, robots=pack.count, rc=scenario.comm.range,
            rs=scenario.sensing.range, robot_radius=pack.radius, seed=run.seed,
            path_length_per_robot=[0.0] * pack.count,
        )  # fmt: skip
        self.summary.swath_bound_s = swath_bound(
            self.coverage.total, pack.count, scenario.comm.range, scenario.sensing.range, pack.max_speed
        )
        self._nlp_ms: list[float] = []
        self._travelled = np.zeros(pack.count)
        self._mode: str | None = None
        self._previous_motion: MotionPlan | None = None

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
        positions = self.physics.step(velocities)
        travelled = np.linalg.norm(positions - previous, axis=1)
        self._travelled += travelled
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
        self.metrics.note(coverage, self.physics.steps * self.physics.dt, float(self._travelled.sum()))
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
        if len(ahead) == 0:
            return None
        points = ahead[:, :, None, :] + self._footprint[None, None, :, :]  # (K, N, F, 2)
        rows, cols = cells_of(points, self.belief.cells.shape)
        hit = (self.belief.cells[rows, cols] == OCCUPIED).any(axis=(0, 2))
        return int(np.argmax(hit)) if hit.any() else None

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

    def _transit_range(self, plan: PackPlan, positions: Points2D) -> float:
        """The range trajopt must hold every tree link within during this move.

        The transit range (see the module docstring), or the longest tree link at
        the start if the pack already stands further apart (then motion toward the
        targets may not stretch it further).
        """
        edges = np.asarray(plan.tree_edges, dtype=np.int64).reshape(-1, 2)
        at_start = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1).max(initial=0.0)
        return max(self.ranges.transit_range, float(plan.link_range), float(at_start) + 1e-6)

    def _min_separation(self, positions: Points2D) -> float:
        """The separation trajopt must keep: ``Ranges.min_separation``, or less if the
        robots already stand closer (tracking error); a motion cannot undo that instantly."""
        if len(positions) < 2:
            return self.ranges.min_separation
        closest = float(pdist(positions).min())
        return min(self.ranges.min_separation, closest - 1e-6)

    def _move(self, plan: PackPlan) -> None:
        positions = self.physics.positions
        transit_range = self._transit_range(plan, positions)
        min_separation = self._min_separation(positions)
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
            return
        self._execute(motion.trajectory)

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
    def run(self) -> Summary:
        """Run to the coverage target, the planner's end, or the iteration limit."""
        began = time.perf_counter()
        summary = self.summary
        run = self.scenario.run
        positions = self.physics.positions
        log.info("episode: %s, planner %s, N=%d, R_c=%g, R_s=%g, seed %d, to coverage %g or %d iterations",
                 summary.scenario, summary.planner, summary.robots, summary.rc, summary.rs, summary.seed,
                 run.coverage_target, run.max_iterations)  # fmt: skip
        if self.recorder is not None:
            self.recorder.start(self.scenario.to_toml(), self.setup.world, len(positions))
            self.recorder.physics_step(0, 0.0, positions, self.comm_model.links(positions),
                                       self.monitor.observe(positions))  # fmt: skip
        termination = "max iterations"
        try:
            for iteration in range(run.max_iterations + 1):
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
                    termination = "coverage target reached"
                    break
                if iteration == run.max_iterations:
                    break
                plan = self.planner.plan(self.belief, self.physics.positions, self.external_nodes)
                if plan.mode != self._mode:
                    self._event(f"iteration {iteration}: mode {self._mode} -> {plan.mode}")
                    self._mode = plan.mode
                if plan.termination is not None:
                    termination = plan.termination
                    break
                self._log_plan(iteration, coverage, plan)
                self._move(plan)
        except KeyboardInterrupt:
            termination = "interrupted"
            raise
        finally:
            summary.termination = termination
            summary.sim_time = self.physics.steps * self.physics.dt
            summary.path_length_per_robot = self._travelled.tolist()
            summary.path_length_total = float(self._travelled.sum())
            summary.connectivity_violations = self.monitor.violations
            summary.min_link_margin = self.monitor.min_margin
            summary.collisions = self.physics.obstacle_contacts
            summary.nlp.median_ms = statistics.median(self._nlp_ms) if self._nlp_ms else None
            self.metrics.finish(summary)
            summary.wall_s = time.perf_counter() - began
            self._event(f"end: {termination} at iteration {summary.iterations}, coverage {summary.coverage_final:.3f}")
            if self.recorder is not None:
                self.recorder.flush()
        return summary
