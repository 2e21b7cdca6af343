"""Scripted faults: the ``[[events]]`` tables and when each one fires.

Each event fires once, at a sim time (``at``, seconds) or at the start of a planning
round (``at_iteration``), and is one ``kind``:

================ ============================ ==============================================
``kind``         its key                      what happens
================ ============================ ==============================================
``robot_failure`` ``robot = k``                robot k stops where it is and its radio goes
                                              silent: it leaves the network for good
``comm_range``   ``range = R``                R_c becomes R for everyone
``robot_join``   ``position = [x, y]``        a new robot appears there, or at the nearest
                                              clear point if a robot stands there (it must be
                                              free and within the radio's reach of where the
                                              pack can go: ``sim/joins.py``)
``base_stop``                                 the base stops where it is
``base_resume``                               the base drives on from there
================ ============================ ==============================================

A timed event fires at the first physics step at or after ``at`` (a move in progress
goes on; the next round plans for the changed network). An event that disconnects the
network (a failed relay, a shorter range) opens a *reconnect window*: the monitor counts
its steps as ``disconnected_by_event_steps`` instead of violations, and the planner's
first job is to rejoin the survivors and the base (``planner/reconnect.py``); the window
closes at the first step at which they are connected again, and the summary reports
that time as the event's ``time_to_reconnect_s``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from sim.config import MAX_ITERATIONS, MAX_LENGTH, MAX_ROBOTS, require

EVENT_KINDS: dict[str, tuple[str, ...]] = {
    "robot_failure": ("robot",),
    "comm_range": ("range",),
    "robot_join": ("position",),
    "base_stop": (),
    "base_resume": (),
}
"""Event kind -> the keys it needs (and the only ones besides ``kind``, ``at`` and ``at_iteration``)."""

_KIND_KEYS = ("robot", "range", "position")


@dataclass(frozen=True)
class EventConfig:
    """One scripted event (``[[events]]``).

    Attributes:
        kind: one of ``EVENT_KINDS``.
        at: sim time it fires [s]; give this or ``at_iteration``.
        at_iteration: the planning round it fires before.
        robot: ``robot_failure``: the robot's index.
        range: ``comm_range``: the new R_c [map units].
        position: ``robot_join``: where the new robot appears [map units].
    """

    ACCEPTED: ClassVar[dict[str, str]] = {"kind": f", one of {', '.join(EVENT_KINDS)}"}
    """Shown after the type when a required key is missing."""

    kind: str
    at: float | None = None
    at_iteration: int | None = None
    robot: int | None = None
    range: float | None = None
    position: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        require(self.kind in EVENT_KINDS, "kind", self.kind, f"one of {', '.join(EVENT_KINDS)}")
        if (self.at is None) == (self.at_iteration is None):
            raise ValueError(f"at={self.at!r}, at_iteration={self.at_iteration!r}: expected exactly one of them "
                             "(at: sim seconds; at_iteration: a planning round)")  # fmt: skip
        require(self.at is None or 0 <= self.at <= MAX_LENGTH, "at", self.at, f"seconds in [0, {MAX_LENGTH:g}]")
        require(self.at_iteration is None or 0 <= self.at_iteration <= MAX_ITERATIONS, "at_iteration",
                self.at_iteration, f"an integer from 0 to {MAX_ITERATIONS}")  # fmt: skip
        needed = EVENT_KINDS[self.kind]
        for key in needed:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: missing; kind = {self.kind!r} needs it")
        for key in _KIND_KEYS:
            value = getattr(self, key)
            if key not in needed:
                require(value is None, key, value, f"not a key of kind = {self.kind!r} (it takes {list(needed)})")
        require(self.robot is None or 0 <= self.robot < MAX_ROBOTS, "robot", self.robot,
                f"a robot index from 0 to {MAX_ROBOTS - 1}")  # fmt: skip
        require(self.range is None or 0 < self.range <= MAX_LENGTH, "range", self.range,
                f"a number in (0, {MAX_LENGTH:g}]")  # fmt: skip

    @property
    def label(self) -> str:
        """A short description for the event log and the summary, e.g. ``robot_failure r2``."""
        if self.kind == "robot_failure":
            detail = f" r{self.robot}"
        elif self.kind == "comm_range":
            detail = f" {self.range:g}"
        elif self.kind == "robot_join" and self.position is not None:
            detail = f" at ({self.position[0]:g}, {self.position[1]:g})"
        else:
            detail = ""
        when = f"t={self.at:g} s" if self.at is not None else f"iteration {self.at_iteration}"
        return f"{self.kind}{detail} ({when})"

    @property
    def disconnects(self) -> bool:
        """True for the kinds that can split the network (and so may open a reconnect window)."""
        return self.kind in ("robot_failure", "comm_range", "base_resume")
