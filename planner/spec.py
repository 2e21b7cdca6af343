"""What every planner knows about the pack, and every length derived from it.

``PackSpec`` is what every planner, the paper's and the baselines, knows about the
robots: their radio (R_c and the comm model), their sensor range and their size.
``physical_margins`` raises the planner's margins (``planner.config.PlannerConfig``) to what
the physics needs at R_c, and ``Ranges`` derives every length the pack keeps from the
spec and those margins, in one place.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import shapely

from core.comm import COMM_MODELS, CommModel, DiscModel, KnownSightModel, make_comm_model
from core.types import Grid
from planner.belief import FREE
from planner.config import PlannerConfig, finite, require


def physical_margins(config: PlannerConfig, spec: PackSpec, halt_slack: float) -> PlannerConfig:
    """``config`` with its margins raised to what the physics needs at ``spec.comm_range``.

    A halted robot may stand ``halt_slack`` = 2 (delta + max_speed * dt) further from its
    parent than the trajectory said (both ends of a link off by delta plus one step of
    travel), so the transit range must leave that much below R_c:
    ``transit_margin >= halt_slack / R_c``. The planned link range keeps the configured
    slack below the transit range in map units (``(margin - transit_margin) * R_c`` of the
    default R_c 35 is 1.4 units), so detours stay timeable at any R_c. Wherever the
    configured fractions already cover the halt (R_c >= 28.3 with the default physics)
    nothing changes; at a smaller R_c (``--rc 25``) the fractions grow instead of the run
    being refused.

    Raises:
        ValueError: R_c is below the physical minimum ``halt_slack + detour slack +
            min_separation`` (two robots could not stand apart within the link range).
    """
    comm_range = spec.comm_range
    detour = (config.margin - config.transit_margin) * DETOUR_SLACK_RC
    if config.transit_margin * comm_range >= halt_slack:
        # the configured fractions suffice: keep them, so results at such R_c stay as before
        margin, transit_margin = config.margin, config.transit_margin
    else:
        transit_margin = halt_slack / comm_range
        margin = max(config.margin, transit_margin + detour / comm_range)
    minimum = halt_slack + detour + min_separation(spec, config)
    if comm_range < minimum:
        raise ValueError(
            f"range={comm_range:g}: R_c must be >= 2*(deviation_limit + max_speed*physics_dt) + "
            f"{detour:g} (detour slack) + 2*radius + clearance = {minimum:g}"
        )
    return replace(config, margin=margin, transit_margin=transit_margin)


DETOUR_SLACK_RC = 35.0
"""R_c at which the configured ``margin - transit_margin`` fixes the detour slack in map units
(the paper's default R_c) [map units]."""


@dataclass(frozen=True)
class PackSpec:
    """What every planner knows about the pack.

    Attributes:
        comm_range: R_c in the paper: no two robots further apart are ever linked [map units].
        sensing_range: R_s in the paper: the lidar's range [map units].
        robot_radius: radius of each (circular) robot [map units].
        comm_model: the ``[comm] model`` (``core.comm.COMM_MODELS``) that decides which
            robots within R_c are linked; the planner builds it on what it knows.
    """

    comm_range: float
    sensing_range: float
    robot_radius: float
    comm_model: str = "disc"

    def __post_init__(self) -> None:
        require(finite(self.comm_range) and self.comm_range > 0, "comm_range", self.comm_range, "a number > 0")
        require(
            finite(self.sensing_range) and self.sensing_range > 0, "sensing_range", self.sensing_range, "a number > 0"
        )
        require(
            finite(self.robot_radius) and self.robot_radius >= 0, "robot_radius", self.robot_radius, "a number >= 0"
        )
        require(
            self.comm_model in COMM_MODELS, "comm_model", self.comm_model, f"one of {', '.join(sorted(COMM_MODELS))}"
        )

    def model(self, obstacles: shapely.Geometry | None = None) -> CommModel:
        """The comm model at R_c, judging links among ``obstacles`` (None: none known)."""
        return make_comm_model(self.comm_model, self.comm_range, obstacles)

    def belief_model(self, cells: Grid) -> CommModel:
        """The model the pack plans with on the belief ``(H, W)`` ``cells``: the disc itself, or
        for a wall-aware model ``core.comm.KnownSightModel`` (unknown counts as wall; its
        argument in ``core.radio``), within R_c whatever the model's threshold."""
        if self.comm_model == DiscModel.name:
            return DiscModel(self.comm_range)
        return KnownSightModel.of(self.comm_range, cells == FREE)


def min_separation(spec: PackSpec, config: PlannerConfig) -> float:
    """2 * radius + clearance: the least distance between two robots' centres, at the
    targets and while moving [map units]."""
    return 2 * spec.robot_radius + config.clearance


@dataclass(frozen=True)
class Ranges:
    """Every length the pack keeps, derived once from R_c, the margins and the robots' size.

    One name per quantity in every layer: the planner reads these, and the run loop hands
    ``transit_range`` and ``min_separation`` to the trajectory stage as plain floats.
    They live here, not in ``core.comm``, because they are derived from the planner's
    margins, which :func:`physical_margins` raises to what the physics needs; build them
    from the raised config (:meth:`of`). ``[pack] spacing``, the start-grid gap, is not
    one of them: only the scenario's default formation uses it.

    Attributes:
        comm_range: R_c: no link is longer [map units].
        sensing_range: R_s [map units].
        link_range: R_c * (1 - margin): the longest tree link a plan places at its
            targets, and the radius of Algorithm 2's candidate circles [map units].
        transit_range: R_c * (1 - transit_margin): the longest a tree link may get while
            the pack moves; trajopt's smooth constraint (``core.comm``) [map units].
        step_radius: the start robot's candidate circle and the leader's hop:
            ``[planner] step_radius``, or R_c [map units].
        min_separation: 2 * radius + clearance: the least distance between two robots,
            at the targets and in transit [map units].
        inflation: radius + clearance: how far robot centres keep from known obstacles
            (the roadmap's obstacle growth) [map units].
    """

    comm_range: float
    sensing_range: float
    link_range: float
    transit_range: float
    step_radius: float
    min_separation: float
    inflation: float

    @classmethod
    def of(cls, config: PlannerConfig, spec: PackSpec) -> Ranges:
        """The ranges of ``spec`` under ``config`` (already through :func:`physical_margins`)."""
        return cls(
            comm_range=spec.comm_range,
            sensing_range=spec.sensing_range,
            link_range=spec.comm_range * (1.0 - config.margin),
            transit_range=spec.comm_range * (1.0 - config.transit_margin),
            step_radius=config.step_radius if config.step_radius is not None else spec.comm_range,
            min_separation=min_separation(spec, config),
            inflation=spec.robot_radius + config.clearance,
        )
