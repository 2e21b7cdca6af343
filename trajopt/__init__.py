"""Timed trajectories that keep every tree link within range (paper section II-D).

A standalone library on plain numpy arrays: it imports neither ``sim`` nor
``planner``. The run loop calls ``plan_motion`` and checks the result with
``check_trajectory`` before executing it.
"""

from trajopt.check import check_trajectory, path_deviation
from trajopt.decompose import solve_decomposed, solve_order
from trajopt.fallback import connected_prefix, halt
from trajopt.nlp import interval_count, solve_joint
from trajopt.paths import synchronous_trajectory
from trajopt.plan import plan_motion
from trajopt.straight import solve_straight, straight_closed_form
from trajopt.types import (
    MotionPlan,
    NodeMotion,
    SolveFailure,
    SolverState,
    Trajectory,
    TrajectoryCheck,
    TrajOptConfig,
)

__all__ = [
    "MotionPlan",
    "NodeMotion",
    "SolveFailure",
    "SolverState",
    "TrajOptConfig",
    "Trajectory",
    "TrajectoryCheck",
    "check_trajectory",
    "connected_prefix",
    "halt",
    "interval_count",
    "path_deviation",
    "plan_motion",
    "solve_decomposed",
    "solve_joint",
    "solve_order",
    "solve_straight",
    "straight_closed_form",
    "synchronous_trajectory",
]
