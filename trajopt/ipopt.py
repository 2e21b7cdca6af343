"""Build each NLP once per shape, solve it many times, never raise.

A problem builder takes a shape tuple and returns the symbolic problem with the
bounds of its constraints. ``solve`` caches one ipopt ``nlpsol`` per
(builder, shape, iteration limit, warm or cold) and reports failures as text.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import casadi as ca
import numpy as np
import numpy.typing as npt

from trajopt.types import SolverState

_QUIET = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "expand": True}
# A warm start trusts the previous point: keep it off the bounds only a little,
# and start the barrier parameter small so ipopt does not walk back to the centre.
_WARM = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    "ipopt.mu_init": 1e-4,
}


class Problem(NamedTuple):
    """A symbolic NLP ``min f(x, p) s.t. lower_g <= g(x, p) <= upper_g``."""

    x: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    lower_g: npt.NDArray[np.float64]
    upper_g: npt.NDArray[np.float64]


class Solution(NamedTuple):
    """Primal solution and the state for a later warm start."""

    x: npt.NDArray[np.float64]
    state: SolverState


Builder = Callable[[tuple[int, ...]], Problem]


@functools.lru_cache(maxsize=64)
def _problem(builder: Builder, shape: tuple[int, ...]) -> Problem:
    return builder(shape)


@functools.lru_cache(maxsize=64)
def _solver(builder: Builder, shape: tuple[int, ...], max_iterations: int, warm: bool) -> ca.Function:
    problem = _problem(builder, shape)
    options: dict[str, Any] = {**_QUIET, "ipopt.max_iter": max_iterations, **(_WARM if warm else {})}
    symbols = {"x": problem.x, "p": problem.p, "f": problem.f, "g": problem.g}
    return ca.nlpsol(builder.__name__.strip("_"), "ipopt", symbols, options)


def solve(
    builder: Builder,
    shape: tuple[int, ...],
    *,
    x0: npt.NDArray[np.float64],
    parameters: npt.NDArray[np.float64],
    lower_x: npt.NDArray[np.float64],
    upper_x: npt.NDArray[np.float64],
    max_iterations: int,
    warm_start: SolverState | None = None,
) -> Solution | str:
    """Solve the NLP of ``builder`` at ``shape``; the solution, or ipopt's failure status.

    A ``warm_start`` of the same builder and shape replaces ``x0`` (clipped to the
    new bounds) and supplies the multipliers.
    """
    key: tuple[str | int, ...] = (builder.__name__, *shape)
    warm = warm_start is not None and warm_start.shape == key
    problem = _problem(builder, shape)
    solver = _solver(builder, shape, max_iterations, warm)
    arguments = {"p": parameters, "lbx": lower_x, "ubx": upper_x, "lbg": problem.lower_g, "ubg": problem.upper_g}
    if warm and warm_start is not None:
        arguments.update(x0=np.clip(warm_start.x, lower_x, upper_x), lam_x0=warm_start.lam_x, lam_g0=warm_start.lam_g)
    else:
        arguments["x0"] = np.clip(x0, lower_x, upper_x)
    result = solver(**arguments)
    stats = solver.stats()
    if not stats["success"]:
        return str(stats["return_status"])
    x = np.asarray(result["x"]).ravel()
    if not np.all(np.isfinite(x)):
        return "non-finite solution"
    state = SolverState(
        shape=key, x=x, lam_x=np.asarray(result["lam_x"]).ravel(), lam_g=np.asarray(result["lam_g"]).ravel()
    )
    return Solution(x, state)
