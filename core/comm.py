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
true obstacles (the monitor); the planner with what it knows (the belief's occupied
cells). The disc ignores obstacles. A line-of-sight or path-loss model (issue 15) reads
them.

**What trajopt enforces.** The trajectory NLP can only take a smooth constraint. Every
model links no pair further apart than its ``comm_range``, so the one constraint all
models share is the distance bound ``|p - q| <= transit_range`` with ``transit_range <
comm_range`` (``planner.config.Ranges``): necessary for every model, sufficient for the
disc. The planner's admission (``planner.motion``), the checker (``trajopt.check``) and
the prefix fallback (``trajopt.fallback``) then ask the model itself whether each tree
link holds at every sample.

**Adding a model** is one class and one line: subclass :class:`CostModel` (implement
``costs`` and ``margin_of``; override ``pair_costs`` or ``linked`` only for speed), give
it a ``name`` and a ``margin_unit``, and add its factory to :data:`COMM_MODELS`. Then
``[comm] model = "<name>"`` is accepted by the scenario, and the tests in
``tests/core/test_comm.py`` that run over every registered model cover it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar, Protocol

import numpy as np
import numpy.typing as npt
import shapely

from core.types import Edges, Points2D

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
    """

    name: ClassVar[str]
    margin_unit: ClassVar[str]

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


CommModelFactory = Callable[[float, shapely.Geometry | None], CommModel]
"""Builds a model from R_c [map units] and the obstacles it judges links against (None: none known)."""

COMM_MODELS: dict[str, CommModelFactory] = {
    DiscModel.name: lambda comm_range, obstacles: DiscModel(comm_range),
}
"""``[comm] model`` name -> factory; the one table a new model is registered in."""


def make_comm_model(name: str, comm_range: float, obstacles: shapely.Geometry | None = None) -> CommModel:
    """The model registered as ``name``, for R_c ``comm_range`` among ``obstacles``.

    Raises:
        ValueError: ``name`` is not registered (the message lists the known names).
    """
    if name not in COMM_MODELS:
        raise ValueError(f"model={name!r}: one of {', '.join(sorted(COMM_MODELS))}")
    return COMM_MODELS[name](comm_range, obstacles)
