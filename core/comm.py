"""The radio seam: which robots are linked, and how much slack each link has.

A **comm model** answers, for pairs of points ``(p, q)``:

- ``costs(p, q)``: the link's cost, a number >= 0 that grows as the link gets worse
  (the disc: the distance ``|p - q|``);
- ``margin_of(cost)``: the slack of a link of that cost in the model's unit
  (``margin_unit``), decreasing in the cost, >= 0 exactly when the pair is linked
  (the disc: ``R_c - |p - q|`` map units);
- from those two: ``margins``, ``linked`` (both vectorised over ``(M, 2)`` pairs),
  ``pair_costs`` (condensed over every pair of a position set, in
  ``scipy.spatial.distance.pdist`` order) and ``links`` (the ``(E, 2)`` linked pairs).

Because the margin falls as the cost grows, the pack is connected under the model iff
the largest edge of a minimum spanning tree *of the costs* is linked, and the pack's
margin is ``margin_of`` of that edge. So the connectivity monitor runs one minimum
spanning tree on whatever costs a model gives (``sim/connectivity.py``), with the disc's
costs, the distances, passed through untouched: the disc keeps its fast path.

**Environment.** A model is built for the world it judges links in:
``make_comm_model(name, comm_range, obstacles)``. The ground truth builds it with the
true obstacles (the monitor); the planner builds :class:`KnownSightModel` on what it
knows (``planner.spec.PackSpec.belief_model``). The disc ignores obstacles.

**The wall-aware models** (issue 15), judged on the true obstacles by ``core.radio``:

- ``"line-of-sight"`` (:class:`LineOfSightModel`): linked iff ``|p - q| <= R_c`` and the
  segment pq passes through no obstacle: no piece of it of positive length lies in one
  (touching a corner is not passing through; running along a face is).
  Margin ``R_c - |p - q|`` map units when clear, ``-|p - q|`` when blocked.
- ``"path-loss"`` (:class:`PathLossModel`): log-distance path loss with a wall
  attenuation factor, after MRESim's ``PropModel1`` and the RADAR model of Bahl and
  Padmanabhan: ``SS(p, q) = P_ref - 10 n log10(|p - q| / R_c) - WAF w(p, q)`` with
  ``w`` the walls the segment passes through (pieces of it inside obstacles), linked iff
  ``SS >= threshold``. P_ref = 0 dB by convention (the free-space signal at R_c), so
  ``threshold_db`` defaults to 0 and, with no wall, the range is exactly R_c: the model
  generalises the disc. Defaults n = 2.5, WAF = 20 dB (``RadioParams``). Margin
  ``SS - threshold`` in dB.
- ``"path-loss-thickness"`` (:class:`ThicknessPathLossModel`): the same with ``WAF w``
  replaced by ``thickness_loss_db`` times the map units of the segment inside obstacles.

A ``threshold_db`` below 0 lengthens the free-space range to ``R_c 10^(-threshold /
(10 n))``, the model's ``comm_range``; the planner still plans within R_c.

**What trajopt enforces.** The trajectory NLP can only take a smooth constraint. Every
model links no pair further apart than its ``comm_range``, so the one constraint all
models share is the distance bound ``|p - q| <= transit_range`` with ``transit_range <
comm_range`` (``planner.spec.Ranges``): necessary for every model, sufficient for the
disc. The planner's admission (``planner.motion``), the checker (``trajopt.check``) and
the prefix fallback (``trajopt.fallback``) then ask the model itself whether each tree
link holds at every sample.

**Adding a model** is one class and one line: subclass :class:`CostModel` (implement
``costs`` and ``margin_of``; override ``pair_costs`` or ``linked`` only for speed), give
it a ``name``, a ``margin_unit`` and ``convex``, and add its factory to :data:`COMM_MODELS`. Then
``[comm] model = "<name>"`` is accepted by the scenario, and the tests in
``tests/core/test_comm.py`` that run over every registered model cover it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import ClassVar, Protocol

import numpy as np
import numpy.typing as npt
import shapely

from core.radio import KnownClearance, ObstacleCrossings, as_pairs, sight_costs
from core.radio import RadioParams as RadioParams  # re-exported: the models' parameters belong to the seam
from core.types import Edges, Mask, Points2D

Floats = npt.NDArray[np.float64]
"""``(M,)`` one number per pair."""

Booleans = npt.NDArray[np.bool_]
"""``(M,)`` one flag per pair."""


@lru_cache(maxsize=64)
def pair_indices(count: int) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Row and column of each entry of a condensed pair vector for ``count`` robots (read-only)."""
    rows, cols = np.triu_indices(count, k=1)
    rows.flags.writeable = cols.flags.writeable = False
    return rows, cols


@lru_cache(maxsize=64)
def _pair_table(count: int) -> Edges:
    """``(P, 2)`` int64 rows of :func:`pair_indices` side by side (read-only; a boolean index copies)."""
    table = np.column_stack(pair_indices(count)).astype(np.int64)
    table.flags.writeable = False
    return table


def pair_distances(positions: Points2D) -> Floats:
    """Condensed pairwise distances of ``(N, 2)`` positions, equal to ``pdist(positions)``.

    The same float operations as scipy's euclidean kernel (``sqrt(dx*dx + dy*dy)``),
    without its per-call array-API dispatch, which costs more than the arithmetic for 14 robots.
    """
    positions = np.asarray(positions, dtype=float)
    rows, cols = pair_indices(len(positions))
    dx = positions[rows, 0] - positions[cols, 0]
    dy = positions[rows, 1] - positions[cols, 1]
    return np.sqrt(dx * dx + dy * dy)


class CommModel(Protocol):
    """What every comm model answers (see the module docstring).

    Attributes:
        name: the ``[comm] model`` value that selects it.
        margin_unit: unit of ``margin_of`` and ``margins``, e.g. ``"map units"`` or ``"dB"``.
        comm_range: R_c: no pair further apart than this is ever linked [map units].
        convex: True when a pair linked at two positions of each robot is linked at every
            point between (the disc): then a sampled motion needs no refinement.
    """

    name: ClassVar[str]
    margin_unit: ClassVar[str]
    convex: ClassVar[bool]

    @property
    def comm_range(self) -> float:
        """R_c [map units]."""
        ...

    def costs(self, first: Points2D, second: Points2D) -> Floats:
        """``(M,)`` cost (>= 0, larger is worse) of the link between each ``first[k]`` and ``second[k]``."""
        ...

    def margin_of(self, costs: Floats | float) -> Floats | float:
        """Slack of links of these costs in ``margin_unit``: decreasing, >= 0 iff linked."""
        ...

    def pair_costs(self, positions: Points2D, distances: Floats | None = None) -> Floats:
        """Condensed ``(N (N - 1) / 2,)`` costs of every pair of ``(N, 2)`` positions, in ``pdist``
        order; ``distances`` are their condensed distances, if already computed."""
        ...

    def margins(self, first: Points2D, second: Points2D) -> Floats:
        """``(M,)`` slack of each link in ``margin_unit``; negative where the pair is not linked."""
        ...

    def linked(self, first: Points2D, second: Points2D) -> Booleans:
        """``(M,)`` True where ``first[k]`` and ``second[k]`` are linked."""
        ...

    def links(self, positions: Points2D, distances: Floats | None = None) -> Edges:
        """``(E, 2)`` pairs ``i < j`` of ``(N, 2)`` positions that are linked."""
        ...


class CostModel:
    """Base of the comm models: everything derived from ``costs`` and ``margin_of``.

    A subclass sets ``name`` and ``margin_unit`` and implements ``costs`` and ``margin_of``;
    ``pair_costs`` and ``linked`` have generic versions here that a model may override for speed.
    """

    name: ClassVar[str] = ""
    margin_unit: ClassVar[str] = ""
    convex: ClassVar[bool] = False
    comm_range: float

    def costs(self, first: Points2D, second: Points2D) -> Floats:
        raise NotImplementedError

    def margin_of(self, costs: Floats | float) -> Floats | float:
        raise NotImplementedError

    def pair_costs(self, positions: Points2D, distances: Floats | None = None) -> Floats:
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        rows, cols = pair_indices(len(positions))
        return self.costs(positions[rows], positions[cols])

    def margins(self, first: Points2D, second: Points2D) -> Floats:
        return np.asarray(self.margin_of(self.costs(first, second)), dtype=np.float64)

    def linked(self, first: Points2D, second: Points2D) -> Booleans:
        return self.margins(first, second) >= 0.0

    def links(self, positions: Points2D, distances: Floats | None = None) -> Edges:
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        if len(positions) < 2:
            return np.zeros((0, 2), dtype=np.int64)
        rows, cols = pair_indices(len(positions))
        linked = np.asarray(self.margin_of(self.pair_costs(positions, distances))) >= 0.0
        return np.column_stack([rows[linked], cols[linked]]).astype(np.int64)


@dataclass(frozen=True)
class DiscModel(CostModel):
    """The paper's radio: two robots are linked iff they are at most R_c apart.

    Cost = distance, margin = ``R_c - |p - q|`` [map units]. Obstacles do not matter.

    >>> disc = DiscModel(35.0)
    >>> disc.linked(np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[35.0, 0.0], [0.0, 35.5]])).tolist()
    [True, False]
    >>> disc.margin_of(30.0)
    5.0

    Attributes:
        comm_range: R_c [map units].
    """

    name: ClassVar[str] = "disc"
    margin_unit: ClassVar[str] = "map units"
    convex: ClassVar[bool] = True
    comm_range: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.comm_range) and self.comm_range > 0):
            raise ValueError(f"comm_range={self.comm_range!r}: a number > 0")

    def costs(self, first: Points2D, second: Points2D) -> Floats:
        return np.linalg.norm(np.asarray(first, dtype=np.float64) - np.asarray(second, dtype=np.float64), axis=-1)

    def margin_of(self, costs: Floats | float) -> Floats | float:
        return self.comm_range - costs

    def pair_costs(self, positions: Points2D, distances: Floats | None = None) -> Floats:
        # The hot path of the monitor: the distances are the costs, passed through untouched.
        return pair_distances(positions) if distances is None else distances

    def linked(self, first: Points2D, second: Points2D) -> Booleans:
        return self.costs(first, second) <= self.comm_range

    def links(self, positions: Points2D, distances: Floats | None = None) -> Edges:
        # Every physics step of a recorded run asks this. ``R_c - d >= 0`` iff ``d <= R_c``
        # (an IEEE difference is zero only for equal operands and has the right sign).
        if distances is None or len(distances) == 0:
            return super().links(positions, distances)
        return _pair_table(len(positions))[distances <= self.comm_range]


@dataclass(frozen=True)
class LineOfSightModel(CostModel):
    """Linked iff at most R_c apart and the segment between passes through no obstacle.

    Cost = distance (+ R_c when blocked); margin = ``R_c - cost`` [map units], so a
    blocked link's margin is minus its length.

    Attributes:
        comm_range: R_c [map units].
        crossings: the obstacles the segments are tested against.
    """

    name: ClassVar[str] = "line-of-sight"
    margin_unit: ClassVar[str] = "map units"
    comm_range: float
    crossings: ObstacleCrossings = field(compare=False, repr=False)

    def costs(self, first: Points2D, second: Points2D) -> Floats:
        first, second, distance = as_pairs(first, second)
        return sight_costs(distance, self.comm_range, lambda near: self._blocked(first[near], second[near]))

    def margin_of(self, costs: Floats | float) -> Floats | float:
        return self.comm_range - costs

    def pair_costs(self, positions: Points2D, distances: Floats | None = None) -> Floats:
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        rows, cols = pair_indices(len(positions))
        distance = pair_distances(positions) if distances is None else distances
        first, second = positions[rows], positions[cols]
        return sight_costs(distance, self.comm_range, lambda near: self._blocked(first[near], second[near]))

    def _blocked(self, first: Points2D, second: Points2D) -> Booleans:
        return self.crossings.through(first, second)[0] > 0


@dataclass(frozen=True)
class KnownSightModel(CostModel):
    """The planner's model: linked iff at most R_c apart and the segment runs through space the
    belief knows to be clear (``core.radio.KnownClearance``: unknown counts as wall).

    Conservative for every wall-aware model: a known-clear link within R_c passes through no
    obstacle, so line of sight holds and the path loss is at most the free-space loss at R_c
    (``threshold_db <= 0``). Cost and margin as :class:`LineOfSightModel`'s [map units].

    Attributes:
        comm_range: R_c [map units].
        clearance: the belief's known-clear cells.
    """

    name: ClassVar[str] = "known-sight"
    margin_unit: ClassVar[str] = "map units"
    comm_range: float
    clearance: KnownClearance = field(compare=False, repr=False)

    @classmethod
    def of(cls, comm_range: float, free: Mask) -> KnownSightModel:
        """The model at R_c on a belief whose FREE cells are ``(H, W)`` ``free``."""
        return cls(comm_range, KnownClearance(free))

    def costs(self, first: Points2D, second: Points2D) -> Floats:
        first, second, distance = as_pairs(first, second)
        return sight_costs(distance, self.comm_range, lambda near: self.clearance.blocked(first[near], second[near]))

    def margin_of(self, costs: Floats | float) -> Floats | float:
        return self.comm_range - costs


REFERENCE_DISTANCE = 1e-3
"""Distance below which the path loss no longer grows (``log10`` of 0) [map units]."""


@dataclass(frozen=True)
class PathLossModel(CostModel):
    """``SS = P_ref - 10 n log10(d / R_c) - WAF w`` >= threshold (module docstring).

    Cost = the loss over ``REFERENCE_DISTANCE``: ``10 n log10(d / d0) + WAF w`` [dB];
    margin = ``SS - threshold`` [dB].

    Attributes:
        comm_range: the free-space range ``R_c 10^(-threshold / (10 n))``: no longer link [map units].
        reference_range: R_c, where the free-space signal is P_ref [map units].
        radio: n, WAF, the thickness loss and the threshold.
        crossings: the obstacles the segments are tested against.
    """

    name: ClassVar[str] = "path-loss"
    margin_unit: ClassVar[str] = "dB"
    comm_range: float
    reference_range: float
    radio: RadioParams
    crossings: ObstacleCrossings = field(compare=False, repr=False)

    @classmethod
    def of(cls, reference_range: float, obstacles: shapely.Geometry | None, radio: RadioParams) -> PathLossModel:
        """The model with P_ref at R_c = ``reference_range`` among ``obstacles``."""
        longest = reference_range * 10.0 ** (-radio.threshold_db / (10.0 * radio.exponent))
        return cls(longest, reference_range, radio, ObstacleCrossings(obstacles))

    def attenuation(self, walls: npt.NDArray[np.int64], inside: Floats) -> Floats:
        """``(M,)`` loss [dB] of segments through ``walls`` walls, ``inside`` map units inside obstacles."""
        return np.asarray(self.radio.wall_loss_db * walls, dtype=np.float64)

    def costs(self, first: Points2D, second: Points2D) -> Floats:
        first, second, distance = as_pairs(first, second)
        return self._costs(first, second, distance)

    def pair_costs(self, positions: Points2D, distances: Floats | None = None) -> Floats:
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        rows, cols = pair_indices(len(positions))
        distance = pair_distances(positions) if distances is None else distances
        return self._costs(positions[rows], positions[cols], distance)

    def _costs(self, first: Points2D, second: Points2D, distance: Floats) -> Floats:
        costs = 10.0 * self.radio.exponent * np.log10(np.maximum(distance, REFERENCE_DISTANCE) / REFERENCE_DISTANCE)
        near = distance <= self.comm_range  # a longer link is too weak even in free space
        if near.any():
            walls, inside = self.crossings.through(first[near], second[near])
            costs[near] += self.attenuation(walls, inside)
        return costs

    def margin_of(self, costs: Floats | float) -> Floats | float:
        at_reference = 10.0 * self.radio.exponent * np.log10(self.reference_range / REFERENCE_DISTANCE)
        return at_reference - self.radio.threshold_db - costs


@dataclass(frozen=True)
class ThicknessPathLossModel(PathLossModel):
    """:class:`PathLossModel` with ``thickness_loss_db`` per map unit inside obstacles instead of WAF per wall."""

    name: ClassVar[str] = "path-loss-thickness"

    def attenuation(self, walls: npt.NDArray[np.int64], inside: Floats) -> Floats:
        return np.asarray(self.radio.thickness_loss_db * inside, dtype=np.float64)


CommModelFactory = Callable[[float, shapely.Geometry | None, RadioParams], CommModel]
"""Builds a model from R_c [map units], the obstacles it judges links against (None: none
known) and the path-loss parameters."""

COMM_MODELS: dict[str, CommModelFactory] = {
    DiscModel.name: lambda comm_range, obstacles, radio: DiscModel(comm_range),
    LineOfSightModel.name: lambda comm_range, obstacles, radio: LineOfSightModel(
        comm_range, ObstacleCrossings(obstacles)
    ),
    PathLossModel.name: PathLossModel.of,
    ThicknessPathLossModel.name: ThicknessPathLossModel.of,
}
"""``[comm] model`` name -> factory; the one table a new model is registered in."""


def make_comm_model(
    name: str, comm_range: float, obstacles: shapely.Geometry | None = None, radio: RadioParams | None = None
) -> CommModel:
    """The model registered as ``name``, for R_c ``comm_range`` among ``obstacles``.

    Raises:
        ValueError: ``name`` is not registered (the message lists the known names).
    """
    if name not in COMM_MODELS:
        raise ValueError(f"model={name!r}: one of {', '.join(sorted(COMM_MODELS))}")
    return COMM_MODELS[name](comm_range, obstacles, radio if radio is not None else RadioParams())
