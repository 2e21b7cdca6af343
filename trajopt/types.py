"""Shape aliases and value types of the trajectory optimiser.

Shapes: ``(2,)`` is a point, ``(N, 2)`` the positions of N robots or one polyline,
``(S, N, 2)`` the positions of N robots at S knot times. Units: map units for
lengths, seconds for times, map units/s for speeds.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt

from core.types import Points2D

KnotPositions = Annotated[npt.NDArray[np.float64], Literal["S", "N", 2]]
"""``(S, N, 2)`` positions of N robots at S knot times [map units]."""


METHODS = ("joint", "decomposed")


@dataclass(frozen=True)
class TrajOptConfig:
    """Solver settings of ``plan_motion``.

    Attributes:
        method: ``"joint"`` solves one NLP for the whole tree; ``"decomposed"`` solves
            the paper's pair-then-neighbours sequence (section II-D). Joint is the
            default: it finds a shorter or equal T, fails less often and is faster
            for N >= 5 (see ``python -m bench trajopt``).
        intervals_per_segment: knot intervals per path segment of the longest path.
            The NLP has ``M = intervals_per_segment * max segments`` common knot
            intervals; more intervals give the timing more freedom and cost time.
        use_straight: when every path is one straight segment, first try the paper's
            synchronous straight-line solve (eqs. 1-4).
        max_iterations: ipopt iteration limit per NLP solve.
        warm_start: reuse the primal and dual solution passed to ``plan_motion`` as
            ``warm_start`` when its problem shape matches.
        check_step: time step of the independent check [s]; None picks
            duration / 500. Knot times are always checked too.
        tolerance: slack of the independent check on distances [map units]
            and on speeds [map units/s].
    """

    method: str = "joint"
    intervals_per_segment: int = 2
    use_straight: bool = True
    max_iterations: int = 200
    warm_start: bool = True
    check_step: float | None = None
    tolerance: float = 1e-6

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            hint = difflib.get_close_matches(self.method, METHODS, n=1)
            did_you_mean = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ValueError(f"TrajOptConfig.method: {self.method!r} is not one of {METHODS}{did_you_mean}")
        if self.intervals_per_segment < 1:
            raise ValueError(f"TrajOptConfig.intervals_per_segment: {self.intervals_per_segment} must be >= 1")
        if self.max_iterations < 1:
            raise ValueError(f"TrajOptConfig.max_iterations: {self.max_iterations} must be >= 1")
        if self.intervals_per_segment > 64 or self.max_iterations > 100_000:  # the NLP's size and time
            raise ValueError("TrajOptConfig.intervals_per_segment <= 64 and max_iterations <= 100000 expected, got "
                             f"{self.intervals_per_segment} and {self.max_iterations}")  # fmt: skip
        if self.check_step is not None and not 1e-4 <= self.check_step <= 10:
            raise ValueError(f"TrajOptConfig.check_step: {self.check_step} must be in [0.0001, 10] seconds, or omitted")
        if not 0 <= self.tolerance <= 1:
            raise ValueError(f"TrajOptConfig.tolerance: {self.tolerance} must be in [0, 1]")


@dataclass(frozen=True)
class Trajectory:
    """Piecewise-linear motion of N robots through common knot times.

    Attributes:
        times: ``(S,)`` knot times [s], ``times[0] == 0``, non-decreasing.
        positions: ``(S, N, 2)`` knot positions [map units]; between knots every
            robot moves in a straight line at constant speed.

    >>> t = Trajectory(np.array([0.0, 2.0]), np.array([[[0.0, 0.0]], [[2.0, 0.0]]]))
    >>> t.duration, t.position(1.0).tolist(), t.velocity(5.0).tolist()
    (2.0, [[1.0, 0.0]], [[0.0, 0.0]])
    """

    times: npt.NDArray[np.float64]
    positions: KnotPositions

    @property
    def duration(self) -> float:
        """T, the arrival time of the pack [s]."""
        return float(self.times[-1])

    @property
    def robots(self) -> int:
        """N, the number of robots."""
        return int(self.positions.shape[1])

    def positions_at(self, times: npt.NDArray[np.float64]) -> KnotPositions:
        """``(S, N, 2)`` positions at the ``(S,)`` times, each clamped to [0, duration]."""
        query = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        if len(self.times) == 1:
            return np.repeat(self.positions[:1], len(query), axis=0)
        interval = np.clip(np.searchsorted(self.times, query, side="right") - 1, 0, len(self.times) - 2)
        span = self.times[interval + 1] - self.times[interval]
        # A zero-length interval is a jump of zero length: both knots coincide.
        fraction = np.where(span > 0.0, (query - self.times[interval]) / np.where(span > 0.0, span, 1.0), 1.0)
        start = self.positions[interval]
        return start + fraction[:, None, None] * (self.positions[interval + 1] - start)

    def position(self, t: float) -> Points2D:
        """``(N, 2)`` positions at time ``t`` [map units], t clamped to [0, duration]."""
        return self.positions_at(np.array([t]))[0]

    def velocity(self, t: float) -> Points2D:
        """``(N, 2)`` feed-forward velocity at time ``t`` [map units/s]; zero after the end."""
        if t < 0.0 or t >= self.duration:
            return np.zeros((self.robots, 2))
        interval = int(np.searchsorted(self.times, t, side="right") - 1)
        span = self.times[interval + 1] - self.times[interval]
        return (self.positions[interval + 1] - self.positions[interval]) / span


@dataclass(frozen=True)
class NodeMotion:
    """Nodes of the network whose motion is *given* (a base station on its schedule): the
    tree links to them are constrained like the others, but no solver moves them.

    Over a move each node drives a straight line at constant velocity, for at most
    ``horizon`` seconds (the caller chooses the horizon so that the node's schedule has no
    corner before it); a move never lasts longer. A fixed node has velocity 0 and
    horizon ``inf``.

    Attributes:
        origins: ``(K, 2)`` where each node is at the move's start [map units].
        velocities: ``(K, 2)`` each node's velocity over the move [map units/s].
        edges: ``(F, 2)`` tree links ``(robot, node)`` that must stay within the transit range.
        horizon: the longest the move may last [s].
        transit_range: the longest a robot-node link may get; None for the move's
            ``transit_range`` [map units]. (A robot-robot link that starts long may stay
            as long; a link to a node need not inherit that.)
    """

    origins: Points2D
    velocities: Points2D
    edges: npt.NDArray[np.int64]
    horizon: float = float("inf")
    transit_range: float | None = None
    min_duration: float = 0.0
    """The joint NLP's move lasts at least this long [s] (at most ``horizon``): a pack that
    keeps pace with a moving node, instead of a quick hop and a wait for it."""

    def limit(self, transit_range: float) -> float:
        """The longest a robot-node link may get in a move whose tree links keep ``transit_range``."""
        return transit_range if self.transit_range is None else self.transit_range

    @property
    def moving(self) -> bool:
        """True when some node moves."""
        return bool(np.any(self.velocities != 0.0))

    def positions_at(self, times: npt.NDArray[np.float64]) -> KnotPositions:
        """``(S, K, 2)`` node positions at the ``(S,)`` times (clamped to [0, horizon])."""
        query = np.clip(np.asarray(times, dtype=float), 0.0, self.horizon)
        return self.origins[None] + query[:, None, None] * self.velocities[None]

    def link_lengths(self, trajectory: Trajectory, times: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``(S, F)`` length of every robot-node link at the ``(S,)`` times along ``trajectory``."""
        robots = trajectory.positions_at(times)[:, self.edges[:, 0]]
        nodes = self.positions_at(times)[:, self.edges[:, 1]]
        return np.linalg.norm(robots - nodes, axis=-1)


@dataclass(frozen=True)
class SolveFailure:
    """Why a solve produced no trajectory.

    Attributes:
        reason: ipopt's return status, or a plain reason such as "targets not connected".
        stage: which solve failed, e.g. "input", "straight", "joint", "decomposed: robot 3".
    """

    reason: str
    stage: str


@dataclass(frozen=True)
class SolverState:
    """Primal and dual solution of one NLP, for a warm start of the same shape.

    Attributes:
        shape: the cache key of the NLP (kind, robots, intervals, slots).
        x: primal solution. lam_x, lam_g: bound and constraint multipliers.
        pairs: robot pairs that had separation constraints (joint NLP).
        assignment: the knot grid's corner assignment (joint NLP).
    """

    shape: tuple[str | int, ...]
    x: npt.NDArray[np.float64]
    lam_x: npt.NDArray[np.float64]
    lam_g: npt.NDArray[np.float64]
    pairs: tuple[tuple[int, int], ...] = ()
    assignment: str = ""


@dataclass(frozen=True)
class MotionPlan:
    """What ``plan_motion`` returns.

    Attributes:
        trajectory: the timed motion; always passed the independent check, unless
            the starts themselves violate it (then it is a halt).
        method: "straight", "joint", "decomposed", or "fallback:<name>".
        solve_ms: wall time of the whole call [ms].
        failure: set when the NLP failed and a fallback was used.
        solver_state: the NLP solution, to pass back as ``warm_start`` next time.
    """

    trajectory: Trajectory
    method: str
    solve_ms: float
    failure: SolveFailure | None = None
    solver_state: SolverState | None = field(default=None, repr=False)


@dataclass(frozen=True)
class TrajectoryCheck:
    """Result of the independent sampled check of a trajectory.

    Attributes:
        max_edge: largest tree-edge distance seen [map units].
        closest_distance: smallest distance between any two robots [map units].
        max_speed: largest robot speed [map units/s].
        ok: every edge within transit_range, every pair at least the min_separation asked for apart
            (both up to the tolerance), max_speed respected when given, and no tree
            link dropped by the comm model when one was given.
        worst_edge: ``(parent, child)`` of max_edge, or None without edges.
        worst_edge_time: when max_edge happened [s].
        closest_pair: the robots of closest_distance, or None for one robot.
        closest_time: when closest_distance happened [s].
        broken_link: ``(parent, child)`` of a tree link that held at the start and that the
            comm model drops at some sample, or None.
    """

    max_edge: float
    closest_distance: float
    max_speed: float
    ok: bool
    worst_edge: tuple[int, int] | None
    worst_edge_time: float
    closest_pair: tuple[int, int] | None
    closest_time: float
    broken_link: tuple[int, int] | None = None
