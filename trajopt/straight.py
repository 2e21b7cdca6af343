"""The paper's straight-line solve, eqs. (1)-(4) of section II-D.

Every robot moves ``p_i(t) = p_i(0) + v_i t`` and reaches its target at the same
free time T. The NLP is

    min T  s.t.  p_i(0) + v_i T = target_i          (2)
                 |v_i| <= max_speed
                 |p_i(t) - p_j(t)| <= transit_range     (3), every tree edge

Both robots of an edge move linearly, so their distance is convex in t and (3)
holds on all of [0, T] when it holds at 0 and T (and we add T/2). The optimum is
the closed form ``max_i |target_i - start_i| / max_speed``. Separation is not a
decision: synchronous straight motion fixes every relative path.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from core.types import Edges, Points2D
from trajopt.ipopt import Problem, solve
from trajopt.types import SolveFailure, Trajectory


def straight_closed_form(starts: Points2D, targets: Points2D, max_speed: float) -> float:
    """T of eqs. (1)-(4): ``max_i |target_i - start_i| / max_speed`` [s]."""
    return float(np.max(np.linalg.norm(np.asarray(targets) - np.asarray(starts), axis=1))) / max_speed


def incidence(tree_edges: Edges, robots: int) -> np.ndarray:
    """``(E, N)`` matrix with +1 at each edge's parent and -1 at its child."""
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    matrix = np.zeros((len(edges), robots))
    matrix[np.arange(len(edges)), edges[:, 0]] = 1.0
    matrix[np.arange(len(edges)), edges[:, 1]] = -1.0
    return matrix


def _straight_problem(shape: tuple[int, ...]) -> Problem:
    """Eqs. (1)-(4) for N robots and E tree edges, with the inputs as parameters."""
    robots, edges = shape
    # ---- parameters ----
    start_x, start_y = ca.SX.sym("start_x", robots), ca.SX.sym("start_y", robots)
    target_x, target_y = ca.SX.sym("target_x", robots), ca.SX.sym("target_y", robots)
    edge_matrix = ca.SX.sym("incidence", edges, robots)
    transit_range, max_speed = ca.SX.sym("transit_range"), ca.SX.sym("max_speed")
    # ---- decision variables: eq. (1) slopes (a_i, b_i) and the free time t ----
    slope_x, slope_y = ca.SX.sym("a", robots), ca.SX.sym("b", robots)
    duration = ca.SX.sym("T")

    constraints, lower, upper = [], [], []
    # ---- constraints ----
    # eq. (2): every robot reaches its target at T
    constraints += [start_x + slope_x * duration - target_x, start_y + slope_y * duration - target_y]
    lower += [0.0] * (2 * robots)
    upper += [0.0] * (2 * robots)
    # every robot within its speed limit
    constraints += [max_speed**2 - slope_x**2 - slope_y**2]
    lower += [0.0] * robots
    upper += [ca.inf] * robots
    # eq. (3): every tree link within range at T/2 and T (convex in t, so at all t)
    for fraction in (0.5, 1.0):
        gap_x = ca.mtimes(edge_matrix, start_x + slope_x * fraction * duration)
        gap_y = ca.mtimes(edge_matrix, start_y + slope_y * fraction * duration)
        constraints += [transit_range**2 - gap_x**2 - gap_y**2]
        lower += [0.0] * edges
        upper += [ca.inf] * edges

    return Problem(
        x=ca.vertcat(slope_x, slope_y, duration),
        p=ca.vertcat(start_x, start_y, target_x, target_y, ca.vec(edge_matrix), transit_range, max_speed),
        f=duration,  # eq. (4)
        g=ca.vertcat(*constraints),
        lower_g=np.array(lower, dtype=float),
        upper_g=np.array(upper, dtype=float),
    )


def solve_straight(
    starts: Points2D,
    targets: Points2D,
    tree_edges: Edges,
    *,
    transit_range: float,
    max_speed: float,
    max_iterations: int = 200,
) -> Trajectory | SolveFailure:
    """Solve eqs. (1)-(4) with ipopt; a two-knot trajectory, or why it failed."""
    starts, targets = np.asarray(starts, dtype=float), np.asarray(targets, dtype=float)
    robots = len(starts)
    edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    displacement = targets - starts
    closed_form = straight_closed_form(starts, targets, max_speed)
    if closed_form == 0.0:
        return Trajectory(np.zeros(1), starts[None])
    guess_duration = 1.5 * closed_form  # strictly feasible speeds
    x0 = np.concatenate([displacement[:, 0] / guess_duration, displacement[:, 1] / guess_duration, [guess_duration]])
    parameters = np.concatenate([
        starts[:, 0], starts[:, 1], targets[:, 0], targets[:, 1],
        incidence(edges, robots).ravel(order="F"), [transit_range, max_speed],
    ])
    lower_x = np.concatenate([np.full(2 * robots, -np.inf), [0.0]])
    solution = solve(
        _straight_problem, (robots, len(edges)), x0=x0, parameters=parameters,
        lower_x=lower_x, upper_x=np.full(len(x0), np.inf), max_iterations=max_iterations,
    )
    if isinstance(solution, str):
        return SolveFailure(reason=solution, stage="straight")
    duration = float(solution.x[-1])
    # eq. (2) holds to ipopt's tolerance; store the exact targets as the last knot.
    return Trajectory(np.array([0.0, max(duration, closed_form)]), np.stack([starts, targets]))
