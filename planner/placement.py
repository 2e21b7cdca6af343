"""Algorithms 1 and 2 (paper section II-C): the start robot, the DFS placement, draw-in and hold.

``Placement`` places a pack on one :class:`planner.round.Round`; it keeps no state
between calls (the pack planner, ``planner/pack.py``, keeps the modes and goals).

Admissible candidates are inside the map, clear of the inflated known obstacles, spaced from the
targets already assigned, reachable, in plain sight of their circle's centre and trackable
(``planner/admission.py`` argues each test).

A robot with no admissible candidate
first stays put if its parent's new position is within range (with ``tether_guard``: and
a known path of at most two transit ranges joins them, ``planner/tether.py``), then tries circles of
2/3 and 1/3 of the link range, then points on its parent's path; if even that fails
the whole pack holds still this iteration, which keeps every link as it is.

**External nodes** (a base station, ``core/nodes.py``) are vertices of the same tree
whose target is where they stand:

* the DFS may root at a node (Algorithm 1's start robot is chosen over every vertex):
  its hop circle is still evaluated, so the gain around it counts toward the mode
  switch, but it stays;
* a node reached as a DFS child stays if its parent's new position is within the link
  range, else the DFS is stuck; its own children are placed on the circle around it;
* decision: a DFS that gets stuck or leaves the whole pack holding is walked again
  from the first node, pinned as its root (the tree propagation from the base of the
  paper's refs [1], [2]); only if that is stuck too do the shorter hops and holding follow;
* the pack draws in toward the first node, whatever root was asked for: drawing in
  toward any other root would move the node toward its parent.

Each node therefore ends every plan within the link range of its tree neighbours at
the targets, by the same check (``round.package``) as every robot's link.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.polyline import point_along
from core.types import Point2D, Points2D
from planner.admission import in_sight, spaced, trackable
from planner.config import PlannerConfig
from planner.convoy import ConvoyMove
from planner.graph import edge_lengths, spanning_tree, tree_edges
from planner.interface import PackPlan
from planner.motion import clear_of_standing
from planner.round import Round, Stuck, best, circle, package, samples_near_end
from planner.scoring import candidate_metric, pack_gain, spreads
from planner.spec import PackSpec, Ranges
from planner.tether import path_short

Debug = npt.NDArray[np.float64]
"""A plan's optional debug arrays (``frontier_goal``, ``leader_path``), passed through to :class:`PackPlan`."""

FALLBACK_RINGS = (2.0 / 3.0, 1.0 / 3.0)
"""Radii of the inner candidate circles tried when the outer one has nothing admissible
[fraction of the link range]."""

CONTRACT_GAP = 10.0
"""How far short of its parent's new position a robot stops when the pack draws in [map units]."""

HOP_FRACTIONS = (1.0, 0.5, 0.25)
"""Lengths tried for the root's move (Algorithm 1's start robot, Algorithm 3's leader),
as fractions of ``step_radius``, before the pack draws in: a shorter hop leaves the
others less to follow."""

NODE_REACH_TOLERANCE = 1e-9
"""Float slack when an external node checks its parent's distance [map units]."""


class Placement:
    """Algorithms 1-2 and their fallbacks for the pack planner.

    Args:
        config: tuning.
        spec: the pack's ranges and robot radius.
    """

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        self.config = config
        self.spec = spec
        self.ranges = Ranges.of(config, spec)
        self.comm_model = spec.model()  # the disc needs no obstacles; issue 15's models will get the known ones

    @property
    def link_range(self) -> float:
        """``Ranges.link_range``: the longest link a plan contains [map units]."""
        return self.ranges.link_range

    @property
    def transit_range(self) -> float:
        """``Ranges.transit_range``: the longest a link may get while the pack moves [map units]."""
        return self.ranges.transit_range

    @property
    def step_radius(self) -> float:
        """``Ranges.step_radius``: the start robot's candidate circle and the leader's hop [map units]."""
        return self.ranges.step_radius

    @property
    def hop_radius(self) -> float:
        """Algorithm 1's start robot's circle: ``hop_scale * step_radius`` [map units]."""
        return self.config.hop_scale * self.ranges.step_radius

    @property
    def min_separation(self) -> float:
        """``Ranges.min_separation``: the least distance between two targets [map units]."""
        return self.ranges.min_separation

    # ---- Algorithms 1 and 2 ----

    def dfs_plan(
        self, round_: Round, start: int | None = None, fractions: tuple[float, ...] = HOP_FRACTIONS
    ) -> tuple[PackPlan, float]:
        """Algorithm 1 (start robot) then Algorithm 2 (DFS); also the best V seen.

        If the DFS cannot place every robot, the start robot's circle shrinks
        (``HOP_FRACTIONS``) before the pack holds still.
        """
        # Algorithm 1: the start robot (largest visibility gain where it stands, in the paper)
        if start is None:
            start = self.start_robot(round_)
        best_visibility = 0.0
        for fraction in fractions:
            round_.reset()
            spread = spreads(round_)
            radius = self.hop_radius if spread else self.step_radius
            candidates = circle(round_.positions[start], radius * fraction, self.config.angles)
            if spread and self.config.hop_rings and radius != self.step_radius:
                near = circle(round_.positions[start], self.step_radius * fraction, self.config.angles)
                candidates = np.concatenate([near, candidates])
            visibility = round_.gain(candidates)
            distance, via = round_.distances.to(start, candidates)
            admissible = (
                round_.roadmap.is_clear(candidates)
                & np.isfinite(distance)
                & in_sight(round_, round_.positions[start], candidates)
            )
            round_.record(start, candidates, visibility, visibility, admissible)
            if admissible.any() and not round_.is_node(start):  # a node's circle counts its gain; it stays
                by_pack = spread and self.config.hop_gain == "pack"
                score = pack_gain(round_, start, candidates) if by_pack else visibility
                chosen = best(score, distance, admissible)
                round_.assign(start, candidates[chosen], round_.distances.path(start, candidates[chosen], via[chosen]))
            else:
                round_.assign(start, round_.settled[start], round_.paths[start])
            plan = self.tree_plan(round_, start, "dfs")
            best_visibility = max(best_visibility, round_.best_visibility())
            if plan is not None:
                return plan, best_visibility
        return self.contract(round_, start, "dfs"), best_visibility

    def start_robot(self, round_: Round) -> int:
        """Algorithm 1's start robot: the largest visibility gain where it stands (the paper),
        or with ``start_robot = "max-degree"`` the most neighbours within the link range."""
        gains = round_.gain(round_.positions)
        if self.config.start_robot == "max-gain":
            return int(np.argmax(gains))
        gaps = np.linalg.norm(round_.positions[:, None] - round_.positions[None], axis=2)
        degree = np.count_nonzero(gaps <= self.link_range, axis=1) - 1
        return int(np.lexsort((-gains, -degree))[0])

    def tree_plan(self, round_: Round, root: int, mode: str, **debug: Debug) -> PackPlan | None:
        """Place every vertex but ``root`` by the DFS of Algorithm 2 and package the plan.

        With external nodes, a walk that is stuck or holds everyone is walked again from
        the first node (module docstring). Returns None when some robot has no position
        that keeps the tree connected.
        """
        node = round_.first_node
        if node is None:
            return self._walk(round_, root, mode, **debug)
        if not round_.is_node(root):
            plan = self._walk(round_, root, mode, **debug)
            if plan is not None and np.any(plan.targets != round_.settled):
                return plan
            # Stuck or holding (usually: a node's parent moved out of its reach): walk from the node.
            round_.reset()
            root = node
        round_.assign(root, round_.settled[root], round_.paths[root].copy())
        return self._walk(round_, root, mode, **debug)

    def _walk(self, round_: Round, root: int, mode: str, **debug: Debug) -> PackPlan | None:
        """Algorithm 2: the DFS from ``root`` (already assigned) places every other vertex."""
        order, parent = spanning_tree(round_.positions, root, self.link_range, self.comm_model)
        round_.following = mode == "frontier"
        parent = parent.copy()
        for child in order[1:]:
            adopted = self._place_under_any(round_, int(child), int(parent[child]))
            if adopted is None:
                return None
            parent[child] = adopted
        return package(round_, root, mode, None, tree_edges(order, parent), self.link_range, **debug)

    def contract(self, round_: Round, root: int, mode: str, **debug: Debug) -> PackPlan:
        """The pack draws in: ``root`` stays, every other robot moves along its shortest path
        toward its parent's new position until ``CONTRACT_GAP`` short of it (or stays).

        Used when no hop can be followed, typically a pack stretched link by link through
        clutter: a compact pack can move again next iteration. Holds if even this fails.
        With external nodes the root is the first node, and every other node stays.
        """
        if round_.first_node is not None:
            root = round_.first_node  # drawing in toward any other root would move the node
        round_.reset()
        here = round_.positions
        round_.assign(root, round_.settled[root], round_.paths[root].copy())
        order, parent = spanning_tree(here, root, self.link_range, self.comm_model)
        longest = self.link_range
        for child in (int(c) for c in order[1:]):
            round_.parent[child] = int(parent[child])
            goal = round_.targets[parent[child]]
            # a link that is already longer (tracking error) may stay as long, not grow
            limit = max(self.link_range, float(np.linalg.norm(here[child] - here[parent[child]])))
            if round_.is_node(child):
                given = round_.settled[child]
                if np.linalg.norm(given - goal) > limit:
                    return self.hold(round_, root, mode, None)
                round_.assign(child, given, round_.paths[child].copy())
                longest = max(longest, float(np.linalg.norm(given - goal)))
                continue
            distance, via = round_.distances.to(child, goal[None])
            if np.isfinite(distance[0]):
                route = round_.distances.path(child, goal, int(via[0]))
            elif round_.roadmap.segments_clear(here[child][None], goal[None])[0]:
                # the parent stands inside an inflated obstacle: head straight for it
                route, distance = np.stack([here[child], goal]), np.array([np.linalg.norm(goal - here[child])])
            else:
                route, distance = here[child][None].copy(), np.zeros(1)
            target, path = point_along(route, max(float(distance[0]) - CONTRACT_GAP, 0.0))
            stay = (here[child], here[child][None].copy())
            # strictly first; a robot that can only stay may then leave the spacing to the
            # trajectory stage, which times the others past it or stops short of it
            waiting = np.flatnonzero(~round_.assigned)
            waiting = waiting[waiting != child]
            for (spot, spot_path), strict in (((target, path), True), (stay, True), (stay, False)):
                # keep clear of the robots still to be placed too: they may have to stay, so the
                # whole path, exactly (a stay left in a path's way is a motion the stage cuts at t = 0)
                clear_of_waiting = np.all(np.linalg.norm(here[waiting] - spot, axis=1) >= self.min_separation)
                # (a stay's one-point path passes clear_of_standing at once)
                clear_of_waiting = clear_of_waiting and clear_of_standing([spot_path], here[waiting],
                                                                          self.min_separation)[0]  # fmt: skip
                if (
                    np.linalg.norm(spot - goal) <= limit
                    and spaced(round_, spot[None], self.min_separation)[0]
                    and (clear_of_waiting or spot_path is stay[1])
                    and self._trackable(round_, child, spot_path, strict, waiting)
                ):
                    round_.assign(child, spot, spot_path)
                    longest = max(longest, float(np.linalg.norm(spot - goal)))
                    break
            else:
                return self.hold(round_, root, mode, None)
        return package(round_, root, mode, None, tree_edges(order, parent), longest, **debug)

    def _place_under_any(self, round_: Round, child: int, parent: int) -> int | None:
        """Place ``child`` under its DFS parent or, failing that, under another placed robot
        within the link range of it now (nearest first); return the parent used, or None."""
        here = round_.positions[child]
        placed = np.flatnonzero(round_.assigned)
        gaps = np.linalg.norm(round_.positions[placed] - here, axis=1)
        # linked now under the model too (the disc: always, within the link range), so that the
        # admission's "a link that holds at the start holds throughout" covers the new link
        linked = self.comm_model.linked(np.repeat(here[None], len(placed), axis=0), round_.positions[placed])
        others = [
            int(p) for p in placed[np.argsort(gaps)]
            if p != parent and gaps[placed == p][0] <= self.link_range and linked[placed == p][0]
        ]  # fmt: skip
        for candidate in [parent, *others]:
            round_.parent[child] = candidate
            try:
                self._place(round_, child, candidate)
            except Stuck:
                continue
            return candidate
        return None

    def _place(self, round_: Round, robot: int, parent: int) -> None:
        """Algorithm 2's step for one robot: best metric gain around the parent's new position."""
        centre = round_.targets[parent]
        if round_.is_node(robot):
            # a node is not placed: it stays (or drives on), if its parent's new position keeps it in reach
            given = round_.settled[robot]
            if np.linalg.norm(given - centre) > self.link_range + NODE_REACH_TOLERANCE:
                raise Stuck
            round_.assign(robot, given, round_.paths[robot].copy())
            return
        candidates = circle(centre, self.link_range, self.config.angles)
        offset = round_.positions[robot] - round_.positions[parent]
        if (
            self.config.keep_formation
            and spreads(round_)
            and not round_.following
            and np.linalg.norm(offset) <= self.link_range
        ):
            # the spot that keeps its place beside its parent: the pack moves as one, no detour
            candidates = np.concatenate([candidates, (centre + offset)[None]])
        if round_.following:
            # Algorithm 3's chain: nothing new is in sight, so a robot keeps up with its
            # parent by the shortest admissible move, staying put if it can.
            rings = [circle(centre, self.link_range * f, self.config.angles) for f in FALLBACK_RINGS]
            here = round_.positions[robot][None]
            inside = here if np.linalg.norm(here[0] - centre) <= self.link_range else np.empty((0, 2))
            candidates = np.concatenate([candidates, *rings, inside])
        if self._place_among(round_, robot, candidates, centre, record=True):
            return
        # No admissible candidate: keep the tree connected another way.
        here = round_.positions[robot]
        if (
            np.linalg.norm(here - centre) <= self.link_range
            and spaced(round_, here[None], self.min_separation)[0]
            and self._trackable(round_, robot, here[None])
            and (not self.config.tether_guard or path_short(round_, robot, centre, self.transit_range))
        ):
            round_.assign(robot, here, here[None].copy())
            return
        ring_points = np.concatenate([circle(centre, self.link_range * f, self.config.angles) for f in FALLBACK_RINGS])
        if self._place_among(round_, robot, ring_points, centre, record=False):
            return
        along = samples_near_end(round_.paths[parent], self.link_range)
        if self._place_among(round_, robot, along, None, record=False):
            return
        raise Stuck

    def _place_among(
        self, round_: Round, robot: int, candidates: Points2D, anchor: Point2D | None, record: bool
    ) -> bool:
        """Assign ``robot`` the admissible candidate with the largest metric gain, if any."""
        visibility = round_.gain(candidates)
        distance, via = round_.distances.to(robot, candidates)
        price = self.config.travel_price if spreads(round_) else "path"
        admissible = (
            round_.roadmap.is_clear(candidates)
            & np.isfinite(distance)
            & spaced(round_, candidates, self.min_separation)
        )
        if anchor is not None:
            admissible &= in_sight(round_, anchor, candidates)
        reachable = np.flatnonzero(admissible)
        paths = {int(i): round_.distances.path(robot, candidates[i], via[i]) for i in reachable}
        swept = paths if round_.swath_gain == "paths" and round_.claimed is not None else None
        metric = candidate_metric(price, round_, candidates, distance, swept)
        admissible[reachable] = self._trackable_all(round_, robot, list(paths.values()))
        if record:
            round_.record(robot, candidates, visibility, metric, admissible)
        if not admissible.any():
            return False
        chosen = best(metric, distance, admissible)
        round_.assign(robot, candidates[chosen], paths[chosen])
        return True

    def _trackable(
        self, round_: Round, robot: int, path: Points2D, strict: bool = True, waiting: Sequence[int] = ()
    ) -> bool:
        """Whether the synchronous schedule along ``path`` keeps ``robot``'s parent link
        (and, when ``strict``, its spacing from every robot already placed, and from the
        ``waiting`` robots where they stand)."""
        return bool(self._trackable_all(round_, robot, [path], strict, waiting)[0])

    def _trackable_all(
        self, round_: Round, robot: int, paths: list[Points2D], strict: bool = True, waiting: Sequence[int] = ()
    ) -> npt.NDArray[np.bool_]:
        """``(M,)`` :meth:`_trackable` for each of ``paths``, in one batch (``admission.trackable``)."""
        return trackable(round_, robot, paths, self.transit_range, self.min_separation, self.comm_model,
                         self.config.exact_spacing, strict, waiting)  # fmt: skip

    # ---- packaging ----

    def package_move(self, round_: Round, leader: int, move: ConvoyMove, debug: dict[str, Debug]) -> PackPlan:
        """A convoy, gather or retreat move as a plan; its links may be as long as the transit range
        (``link_range`` then says how long, at the start and at the targets)."""
        round_.reset()
        round_.targets, round_.paths = move.targets, move.paths
        # the move holds each link within its path gap: no longer than at either end
        longest = max(
            float(edge_lengths(move.targets, move.edges).max(initial=0.0)),
            float(edge_lengths(round_.positions, move.edges).max(initial=0.0)),
        )
        return package(round_, leader, "frontier", None, move.edges, max(longest, self.link_range), **debug)

    def hold(
        self,
        round_: Round,
        root: int,
        mode: str,
        termination: str | None,
        order: npt.NDArray[np.intp] | None = None,
        parent: npt.NDArray[np.intp] | None = None,
    ) -> PackPlan:
        """Every robot stays where it is; the tree's links stay as long as they are."""
        if order is None or parent is None:
            order, parent = spanning_tree(round_.positions, root, self.link_range, self.comm_model)
        edges = tree_edges(order, parent)
        round_.targets = round_.settled.copy()
        round_.paths = round_.stay_paths()
        longest = float(edge_lengths(round_.settled, edges).max(initial=0.0))
        return package(round_, root, mode, termination, edges, max(self.link_range, longest))
