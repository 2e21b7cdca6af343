"""The population-and-utility baseline (Rooker and Birk; the paper's refs [3] and [13]).

Every iteration (one "time step", as in the paper's section III comparison):

1. draw a population of ``members`` random joint moves: in each, every robot takes
   one of the 8 compass steps of length ``step``, or stays. Member 0 is always
   "everyone stays";
2. score each member. A member that breaks connectivity or puts two robots in the
   same place scores ``-3 N``. Otherwise its utility is the sum over robots of
   ``-(path distance from the robot's new position to the nearest frontier)``, and
   a robot whose step is blocked (it would leave the map or cross a known
   obstacle) scores ``-3`` instead and stays where it is;
3. execute the best member. When that is "everyone stays" the step is a *stall*
   (``stalls`` counts them): the deadlock the paper reports for this method.

Decision: the path distances are measured in units of the map's half perimeter
``W + H`` and clipped to 1, so each robot's distance term lies in ``[-1, 0]``. Then
the method's fixed penalties keep their meaning whatever the map size: a blocked
step (-3) is worse than any legal one, and a disconnected or colliding member
(-3 N) is worse than "everyone stays" (at least -N), so it is never executed.

"Connected" uses the plan's link range R_c (1 - margin), like the pack planner: a
member keeps the links that hold now (under the comm model) and end within it; a
link already longer than that but within R_c (tracking drift) may be kept if it
does not grow. Under a wall-aware model (line of sight, path loss) the comm model is
the pack planner's, ``KnownSightModel`` rebuilt on the belief at every call (unknown
counts as wall), and a kept link must also hold under it at every instant of the
straight synchronous move, sampled ``MODEL_GAP`` apart (``planner.motion``), since line
of sight is not convex in time (issue 15). "The same place"
means closer than ``2 radius + clearance + SEPARATION_CUSHION``: the trajectory stage
refuses robots closer than ``2 radius + clearance``, and tracking puts a robot up to
the loop's deviation limit off its plan.

The plan's tree is a minimum spanning tree of the links kept at both ends of the
move, so straight synchronous motion keeps it connected (convexity for the disc, the
sampled check above for the wall-aware models).

Path distances come from a Dijkstra over a grid of ``FIELD_CELL``-cell blocks, from
every frontier block at once, recomputed every iteration; unknown space counts as
free, as in the pack planner.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import depth_first_order, dijkstra, minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from core.nodes import ExternalNode
from core.types import Edges, Points2D
from planner.belief import OCCUPIED, BeliefMap
from planner.config import PlannerConfig
from planner.interface import PackPlan, fixed_node_positions
from planner.motion import MODEL_GAP
from planner.spec import PackSpec, Ranges

STEP = 4.0
"""s: length of one compass step [map units]."""

MEMBERS = 100
"""k: joint moves drawn per iteration, the all-stay member included."""

BLOCKED_PENALTY = 3.0
"""Utility of a robot whose step is blocked (negated)."""

INVALID_PENALTY_PER_ROBOT = 3.0
"""A disconnected or colliding member scores ``-this * N``."""

SEPARATION_CUSHION = 1.0
"""Extra distance kept between robots on top of ``2 radius + clearance`` [map units]."""

FIELD_CELL = 2
"""Side of the blocks the frontier-distance grid is built on [cells]."""

COMPASS = np.array(
    [[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [0, 0]], dtype=np.float64
)
"""The 8 compass directions and "stay" (index 8); diagonals are normalised below."""
STAY = 8
_UNIT = COMPASS / np.maximum(np.linalg.norm(COMPASS, axis=1, keepdims=True), 1.0)


class PopulationPlanner:
    """Random joint compass moves scored by their distance to the frontier.

    Args:
        config: the scenario's planner tuning (``margin`` and ``clearance`` are used).
        spec: the pack's ranges and robot radius.
        rng: draws the population; the run seed makes it reproducible.
        step: s, the compass step [map units].
        members: k, the population size.

    Attributes:
        stalls: iterations at which the best member was "everyone stays".
        invalid_members: members rejected so far for breaking connectivity or colliding.
    """

    name = "population"

    def __init__(
        self,
        config: PlannerConfig,
        spec: PackSpec,
        rng: np.random.Generator,
        step: float = STEP,
        members: int = MEMBERS,
    ) -> None:
        if step <= 0 or members < 1:
            raise ValueError(f"step={step!r}, members={members!r}: need step > 0 and members >= 1")
        self.config = config
        self.spec = spec
        self.rng = rng
        self.step = float(step)
        self.members = int(members)
        self.stalls = 0
        self.invalid_members = 0
        self.ranges = Ranges.of(config, spec)
        self.comm_model = spec.model()

    @property
    def link_range(self) -> float:
        """R_c * (1 - margin): the longest link a move may create [map units]."""
        return self.ranges.link_range

    @property
    def cushioned_separation(self) -> float:
        """Closest two robots may end a step: the minimum separation + cushion [map units]."""
        return self.ranges.min_separation + SEPARATION_CUSHION

    def plan(
        self, belief: BeliefMap, positions: Points2D, external_nodes: Sequence[ExternalNode] = ()
    ) -> PackPlan:
        """Draw, score and pick one joint move from ``(N, 2)`` positions.

        External nodes count as vertices that always stay: a member is connected when
        the robots and the nodes are, and the tree spans both.
        """
        positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        nodes = fixed_node_positions(external_nodes, self.name)
        if not self.comm_model.convex:  # a wall-aware model: judged on what the pack knows now
            self.comm_model = self.spec.belief_model(belief.cells)
        count = len(positions)
        moves = self.rng.integers(0, len(COMPASS), size=(self.members, count))
        moves[0] = STAY
        options = positions[:, None, :] + self.step * _UNIT[None]  # (N, 9, 2)
        blocked = ~_step_clear(belief, positions, options, self.ranges.inflation)
        blocked[:, STAY] = False
        field = FrontierField(belief, self.spec.robot_radius)
        scale = float(belief.width + belief.height)
        cost = np.minimum(field.distance(options.reshape(-1, 2)).reshape(count, -1) / scale, 1.0)
        cost = np.where(blocked, BLOCKED_PENALTY, cost)  # (N, 9)
        effective = np.where(blocked[np.arange(count)[None, :], moves], STAY, moves)  # blocked robots stay
        utility = -cost[np.arange(count)[None, :], moves].sum(axis=1)  # (k,)
        targets = options[np.arange(count)[None, :], effective]  # (k, N, 2)
        valid = self._valid(np.vstack([positions, nodes]), _with_nodes(targets, nodes))
        self.invalid_members += int(np.count_nonzero(~valid))
        score = np.where(valid, utility, -INVALID_PENALTY_PER_ROBOT * count)
        best = int(np.argmax(score))  # ties go to the earliest member, so "everyone stays" wins them
        chosen = targets[best]
        moving = np.any(chosen != positions, axis=1)
        if not moving.any():
            self.stalls += 1
        edges, link_range = self._tree(np.vstack([positions, nodes]), np.vstack([chosen, nodes]))
        inside = np.all(edges < count, axis=1)
        paths = [np.array([positions[i], chosen[i]]) if moving[i] else positions[i][None].copy() for i in range(count)]
        return PackPlan(
            targets=chosen.copy(),
            paths=paths,
            tree_edges=edges[inside],
            mode="frontier",
            termination=None,
            link_range=link_range,
            candidates=options.reshape(-1, 2),
            candidate_visibility=np.zeros(cost.size),
            candidate_metric=-cost.ravel(),
            candidate_robot=np.repeat(np.arange(count, dtype=np.int64), len(COMPASS)),
            candidate_admissible=~blocked.ravel(),  # a step clear of the known obstacles
            external_edges=edges[~inside],
        )

    # ---- validity and the tree ----

    def _admissible_links(
        self,
        positions: Points2D,
        targets: npt.NDArray[np.float64],
        now: npt.NDArray[np.float64],
        new: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.bool_]:
        """Links a move from ``(V, 2)`` positions to ``(..., V, 2)`` targets may keep: pairs linked
        now (under the comm model) that end within the link range, or that do not grow (a
        drifted link). A pair not linked at the start is no link to keep, even if the move
        brings it within range: a tree holding it would be broken at its start. Under a model
        that is not convex the pair must stay linked at every sampled instant too."""
        linked = squareform(np.asarray(self.comm_model.margin_of(self.comm_model.pair_costs(positions))) >= 0.0)
        kept = ((new <= self.link_range) | (new <= now)) & linked
        if self.comm_model.convex:
            return kept
        return kept & self._held_throughout(positions, targets)

    def _held_throughout(self, positions: Points2D, targets: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """``(..., V, V)`` True where a pair stays linked under the comm model at every instant of
        the straight synchronous move, no vertex moving more than ``MODEL_GAP`` between two."""
        shape = targets.shape
        ends = targets.reshape(-1, *positions.shape)  # (k, V, 2)
        count = len(positions)
        longest = float(np.linalg.norm(ends - positions[None], axis=2).max(initial=0.0))
        taus = np.linspace(0.0, 1.0, max(int(np.ceil(longest / MODEL_GAP)), 1) + 1)
        rows, cols = np.triu_indices(count, 1)
        at = positions[None, None] + taus[None, :, None, None] * (ends - positions[None])[:, None]  # (k, T, V, 2)
        held = self.comm_model.linked(at[:, :, rows].reshape(-1, 2), at[:, :, cols].reshape(-1, 2))
        pairs = held.reshape(len(ends), len(taus), len(rows)).all(axis=1)  # (k, P)
        out = np.ones((len(ends), count, count), dtype=bool)
        out[:, rows, cols] = pairs
        out[:, cols, rows] = pairs
        return out.reshape(*shape[:-2], count, count)

    def _valid(self, positions: Points2D, targets: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """``(k,)`` True where a member keeps the pack (with its external nodes, the last
        vertices of ``(V, 2)`` positions and ``(k, V, 2)`` targets) connected and its robots apart."""
        count = len(positions)
        if count == 1:
            return np.ones(len(targets), dtype=bool)
        now = squareform(pdist(positions))
        new = np.linalg.norm(targets[:, :, None, :] - targets[:, None, :, :], axis=3)  # (k, N, N)
        eye = np.eye(count, dtype=bool)
        apart = np.all((new >= self.cushioned_separation) | (new >= now) | eye, axis=(1, 2))
        reach = self._admissible_links(positions, targets, now, new) | eye
        closure = reach.astype(np.int32)
        for _ in range(int(np.ceil(np.log2(count))) + 1):  # transitive closure by squaring
            closure = np.minimum(closure @ closure, 1)
        return apart & np.all(closure[:, 0, :] > 0, axis=1)

    def _tree(self, positions: Points2D, targets: Points2D) -> tuple[Edges, float]:
        """Parent -> child links of a spanning tree kept at both ends (over the robots and then
        the external nodes), and the plan's link range."""
        count = len(positions)
        if count == 1:
            return np.empty((0, 2), dtype=np.int64), self.link_range
        now = squareform(pdist(positions))
        new = squareform(pdist(targets))
        weight = np.maximum(np.maximum(now, new), 1e-12)
        kept = self._admissible_links(positions, targets, now, new) & ~np.eye(count, dtype=bool)
        tree = minimum_spanning_tree(csr_matrix(np.where(kept, weight, 0.0)))
        order, parent = depth_first_order(tree, 0, directed=False, return_predecessors=True)
        if len(order) < count:  # cannot happen for a valid member; keep the loop safe anyway
            raise AssertionError("population member is not connected")
        edges = np.stack([parent[order[1:]], order[1:]], axis=1).astype(np.int64)
        longest = float(weight[edges[:, 0], edges[:, 1]].max(initial=0.0))
        return edges, max(self.link_range, longest)


class FrontierField:
    """Path distance from every point of the map to the nearest frontier cell.

    A Dijkstra over blocks of ``cell`` x ``cell`` cells (8-connected), started from
    every block that holds a frontier cell. A block is blocked when it holds a known
    occupied cell or one within ``radius`` of it.

    Args:
        belief: the pack's map.
        radius: robot radius [map units].
        cell: block side [cells].
    """

    def __init__(self, belief: BeliefMap, radius: float, cell: int = FIELD_CELL) -> None:
        self.cell = cell
        occupied = _dilate(belief.cells == OCCUPIED, int(np.ceil(radius)))
        blocked = _blocks(occupied, cell)
        frontier = _blocks(belief.frontier_mask(), cell) & ~blocked
        self.shape = blocked.shape
        sources = np.flatnonzero(frontier)
        if len(sources) == 0:
            self._distance = np.full(blocked.size, np.inf)
            return
        self._distance = dijkstra(_grid_graph(blocked, float(cell)), directed=False, indices=sources, min_only=True)

    def distance(self, points: Points2D) -> npt.NDArray[np.float64]:
        """``(M,)`` path distance from each point to the nearest frontier, inf if none [map units]."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        rows = np.clip((points[:, 1] // self.cell).astype(np.intp), 0, self.shape[0] - 1)
        cols = np.clip((points[:, 0] // self.cell).astype(np.intp), 0, self.shape[1] - 1)
        return self._distance[rows * self.shape[1] + cols]


def _blocks(mask: npt.NDArray[np.bool_], cell: int) -> npt.NDArray[np.bool_]:
    """``(ceil(H / cell), ceil(W / cell))`` True where a block holds a True cell."""
    height, width = mask.shape
    padded = np.zeros((-(-height // cell) * cell, -(-width // cell) * cell), dtype=bool)
    padded[:height, :width] = mask
    blocks = padded.reshape(padded.shape[0] // cell, cell, padded.shape[1] // cell, cell)
    return np.asarray(blocks.any(axis=(1, 3)), dtype=bool)


def _dilate(mask: npt.NDArray[np.bool_], cells: int) -> npt.NDArray[np.bool_]:
    """``mask`` grown by ``cells`` in every direction (a square; cheap, and conservative)."""
    if cells <= 0 or not mask.any():
        return mask
    grown = mask.copy()
    for _ in range(cells):
        shifted = grown.copy()
        shifted[1:, :] |= grown[:-1, :]
        shifted[:-1, :] |= grown[1:, :]
        shifted[:, 1:] |= shifted[:, :-1].copy()
        shifted[:, :-1] |= shifted[:, 1:].copy()
        grown = shifted
    return grown


def _grid_graph(blocked: npt.NDArray[np.bool_], cell: float) -> csr_matrix:
    """8-connected graph of the free blocks, weighted by centre distance [map units]."""
    height, width = blocked.shape
    index = np.arange(height * width).reshape(height, width)
    free = ~blocked
    rows, cols, weights = [], [], []
    for d_row, d_col in ((0, 1), (1, 0), (1, 1), (1, -1)):
        col_lo, col_hi = max(0, -d_col), width - max(0, d_col)
        a = index[: height - d_row, col_lo:col_hi]
        b = index[d_row:, col_lo + d_col : col_hi + d_col]
        ok = (free[: height - d_row, col_lo:col_hi] & free[d_row:, col_lo + d_col : col_hi + d_col]).ravel()
        rows.append(a.ravel()[ok])
        cols.append(b.ravel()[ok])
        weights.append(np.full(int(ok.sum()), cell * float(np.hypot(d_row, d_col))))
    return csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(height * width,) * 2
    )


def _with_nodes(targets: npt.NDArray[np.float64], nodes: Points2D) -> npt.NDArray[np.float64]:
    """``(k, N + K, 2)`` every member's targets followed by the ``(K, 2)`` nodes, which stay."""
    if not len(nodes):
        return targets
    return np.concatenate([targets, np.broadcast_to(nodes, (len(targets), *nodes.shape))], axis=1)


def _step_clear(
    belief: BeliefMap, positions: Points2D, options: npt.NDArray[np.float64], keep: float
) -> npt.NDArray[np.bool_]:
    """``(N, 9)`` True where the straight step keeps ``keep`` from known obstacles and the map edge.

    The step is sampled every half cell; a sample is clear when no occupied cell
    centre lies within ``keep`` of it.
    """
    count, choices = options.shape[:2]
    height, width = belief.cells.shape
    samples = max(int(np.ceil(np.max(np.linalg.norm(options - positions[:, None], axis=2)) / 0.5)), 1)
    fraction = np.linspace(0.0, 1.0, samples + 1)[1:]
    points = positions[:, None, None, :] + fraction[None, None, :, None] * (options - positions[:, None])[:, :, None]
    flat = points.reshape(-1, 2)
    inside = (flat[:, 0] >= keep) & (flat[:, 0] <= width - keep) & (flat[:, 1] >= keep) & (flat[:, 1] <= height - keep)
    reach = int(np.ceil(keep + 0.5))
    offsets = np.arange(-reach, reach + 1)
    rows = np.floor(flat[:, 1]).astype(np.intp)[:, None, None] + offsets[None, :, None]
    cols = np.floor(flat[:, 0]).astype(np.intp)[:, None, None] + offsets[None, None, :]
    on_map = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    seen = belief.cells[np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)]
    occupied = np.where(on_map, seen == OCCUPIED, False)
    near = np.hypot(rows + 0.5 - flat[:, 1, None, None], cols + 0.5 - flat[:, 0, None, None]) <= keep
    clear = inside & ~np.any(occupied & near, axis=(1, 2))
    return clear.reshape(count, choices, samples).all(axis=2)
