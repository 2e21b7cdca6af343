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
from where its trajectory says it should be (an obstacle just seen, a push), all
robots are commanded to stop on the same step and the planner replans from where
they stand. Trajectories keep tree links within ``R_c (1 - margin)``; a halted
robot is at most ``delta + max_speed * dt`` off its trajectory, so the scenario
must satisfy ``2 (delta + max_speed * dt) <= margin * R_c`` and a halt can never
break a link (checked when the episode is built).

Trajectories are timed for ``TRACKING_SPEED_FRACTION * max_speed`` so the tracker
has speed in hand to correct small errors without hitting the physics speed cap.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.belief import BeliefMap
from planner.config import PackSpec
from planner.interface import make_planner
from planner.types import Points2D
from sim.connectivity import links
from sim.coverage import Coverage
from sim.monitor import ConnectivityMonitor
from sim.physics import Physics
from sim.record import Recorder
from sim.scenario import ScenarioError
from sim.sensing import Lidar
from sim.setup import Setup
from sim.summary import COVERAGE_LEVELS, Summary
from trajopt import check_trajectory, plan_motion

TRACKING_SPEED_FRACTION = 0.95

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
        slack = scenario.planner.margin * scenario.comm.range
        needed = 2 * (run.deviation_limit + pack.max_speed * run.physics_dt)
        if needed > slack + 1e-9:
            raise ScenarioError(
                f"[run] deviation_limit = {run.deviation_limit:g}: a halt could break a link; need "
                f"2*(deviation_limit + max_speed*physics_dt) = {needed:g} <= planner margin * R_c = {slack:g}"
            )
        self.physics = Physics(setup.world, setup.starts, pack.radius, pack.max_speed, run.physics_dt,
                               run.physics_substeps)  # fmt: skip
        self.lidar = Lidar(self.physics.space, scenario.sensing.range, scenario.sensing.ray_count)
        self.belief = BeliefMap.empty(setup.world.width, setup.world.height)
        self.coverage = Coverage(setup.world, setup.starts)
        spec = PackSpec(scenario.comm.range, scenario.sensing.range, pack.radius)
        try:
            self.planner = make_planner(run.planner, scenario.planner, spec, np.random.default_rng(run.seed))
        except ValueError as error:
            raise ScenarioError(f"[run] planner = {run.planner!r}: {error}") from None
        self.monitor = ConnectivityMonitor(scenario.comm.range)
        self.link_range = spec.link_range(scenario.planner.margin)
        self.min_separation = 2 * pack.radius + scenario.planner.clearance
        self.summary = Summary(
            scenario=scenario.name, planner=run.planner, robots=pack.count, rc=scenario.comm.range,
            rs=scenario.sensing.range, robot_radius=pack.radius, seed=run.seed,
            path_length_per_robot=[0.0] * pack.count,
        )  # fmt: skip
        self._nlp_ms: list[float] = []
        self._mode: str | None = None
        self._previous_motion = None

    # ---- sensing and bookkeeping ----
    def _sense(self, positions: Points2D) -> None:
        self.belief.apply_scan(self.lidar.scan(positions))

    def _physics_step(self, velocities: Points2D, previous: Points2D) -> Points2D:
        step = self.physics.steps
        if self.disturbance is not None:
            self.disturbance(step, self.physics)
        positions = self.physics.step(velocities)
        travelled = np.linalg.norm(positions - previous, axis=1)
        self.summary.path_length_per_robot = (np.asarray(self.summary.path_length_per_robot) + travelled).tolist()
        margin = self.monitor.observe(positions)
        if self.recorder is not None:
            sim_time = self.physics.steps * self.physics.dt
            self.recorder.physics_step(self.physics.steps, sim_time, positions,
                                       links(positions, self.scenario.comm.range), margin)  # fmt: skip
        if self.physics.steps % self.scenario.sensing.every == 0:
            self._sense(positions)
        return positions

    def _event(self, text: str, level: str = "INFO") -> None:
        if self.recorder is not None:
            self.recorder.event(text, level)

    def _note_coverage(self, iteration: int) -> float:
        coverage = self.coverage.of(self.belief)
        for level in COVERAGE_LEVELS:
            if self.summary.iterations_to_coverage[level] is None and coverage >= float(level) - 1e-12:
                self.summary.iterations_to_coverage[level] = iteration
        return coverage

    # ---- execution ----
    def _execute(self, trajectory: object) -> bool:
        """Track ``trajectory`` in physics; return False if the guard halted the pack."""
        dt = self.physics.dt
        positions = self.physics.positions
        steps = int(np.ceil(trajectory.duration / dt - 1e-9))  # type: ignore[attr-defined]
        for k in range(steps):
            desired = trajectory.position((k + 1) * dt)  # type: ignore[attr-defined]
            positions = self._physics_step((desired - positions) / dt, positions)
            deviation = np.linalg.norm(positions - desired, axis=1)
            if deviation.max() > self.scenario.run.deviation_limit:
                robot = int(np.argmax(deviation))
                self._physics_step(np.zeros_like(positions), positions)  # everyone stops on the same step
                self.summary.halts += 1
                self._event(f"halt: r{robot} is {deviation[robot]:.2f} off its trajectory; replanning", "WARN")
                return False
        return True

    def _move(self, plan: object) -> None:
        positions = self.physics.positions
        motion = plan_motion(
            positions, list(plan.paths), plan.tree_edges, link_range=plan.link_range,  # type: ignore[attr-defined]
            max_speed=TRACKING_SPEED_FRACTION * self.scenario.pack.max_speed,
            min_separation=self.min_separation, config=self.scenario.trajopt, warm_start=self._previous_motion,
        )  # fmt: skip
        self._previous_motion = motion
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
        verdict = check_trajectory(motion.trajectory, plan.tree_edges, link_range=plan.link_range,  # type: ignore[attr-defined]
                                   min_separation=self.min_separation - 1e-6)  # fmt: skip
        if not verdict.ok:
            nlp.fallbacks += 1
            self._event(f"trajectory rejected by the checker (max edge {verdict.max_edge:.2f}); halting", "ERROR")
            return
        self._execute(motion.trajectory)

    # ---- the loop ----
    def run(self) -> Summary:
        """Run to the coverage target, the planner's end, or the iteration limit."""
        began = time.perf_counter()
        summary = self.summary
        run = self.scenario.run
        positions = self.physics.positions
        if self.recorder is not None:
            self.recorder.start(self.scenario.to_toml(), self.setup.world, len(positions))
            self.recorder.physics_step(0, 0.0, positions, links(positions, self.scenario.comm.range),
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
                plan = self.planner.plan(self.belief, self.physics.positions)
                if plan.mode != self._mode:
                    self._event(f"iteration {iteration}: mode {self._mode} -> {plan.mode}")
                    self._mode = plan.mode
                if plan.termination is not None:
                    termination = plan.termination
                    break
                self._move(plan)
        except KeyboardInterrupt:
            termination = "interrupted"
            raise
        finally:
            summary.termination = termination
            summary.sim_time = self.physics.steps * self.physics.dt
            summary.path_length_total = float(np.sum(summary.path_length_per_robot))
            summary.connectivity_violations = self.monitor.violations
            summary.min_link_margin = self.monitor.min_margin
            summary.collisions = self.physics.obstacle_contacts
            summary.nlp.median_ms = statistics.median(self._nlp_ms) if self._nlp_ms else None
            summary.wall_s = time.perf_counter() - began
            self._event(f"end: {termination} at iteration {summary.iterations}, coverage {summary.coverage_final:.3f}")
            if self.recorder is not None:
                self.recorder.flush()
        return summary
