"""What one episode step reports: to a progress bar, and to the caller of ``reset``/``step``."""

from __future__ import annotations

from dataclasses import dataclass

from planner.interface import PackPlan
from trajopt import MotionPlan


@dataclass(frozen=True)
class Progress:
    """What the progress bar shows after each iteration."""

    iteration: int
    coverage: float
    sim_time: float = 0.0
    """The physics clock then [s]."""


@dataclass(frozen=True)
class Step:
    """What :meth:`Episode.reset` and :meth:`Episode.step` return.

    Attributes:
        iteration: the iteration now sensed (0 after ``reset``).
        coverage: the coverage after sensing (``sim/coverage.py``).
        done: the episode has ended; ``termination`` says why.
        termination: a ``Summary.termination`` value once done, else None.
        plan: the plan this step executed (None after ``reset``, or when the planner ended the run).
        motion: its timed motion (None when no motion was planned).
    """

    iteration: int
    coverage: float
    done: bool
    termination: str | None = None
    plan: PackPlan | None = None
    motion: MotionPlan | None = None
