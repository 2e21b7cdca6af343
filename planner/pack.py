"""The paper's pack planner: Algorithms 1-3 (section II-C and II-E).

Each call of ``PackPlanner.plan`` is one iteration of the paper's loop:

* **DFS mode** (Algorithms 1 and 2). The start robot A is the one with the largest
  visibility gain where it stands (``start_robot = "max-degree"``: the most neighbours);
  it moves to the best-V point of ``angles`` candidates on a circle of ``step_radius``
  around it. A depth-first walk of the connection graph of the *current* positions then places every other robot B on
  the circle of radius R_c * (1 - margin) around its parent's *new* position, at the
  candidate with the largest metric gain M = V / d, d the shortest-path length from
  B's current position. The walk's tree is a spanning tree of the current graph and
  every link has the same ends at the targets, so straight synchronous motion keeps
  each link in range by convexity.
* **Frontier mode** (Algorithm 3) takes over when the best V of all candidates is
  below ``gain_threshold`` or coverage has not grown for ``stall_iterations``
  iterations. Decision: the goal and its robot are the (robot, frontier goal) pair
  with the largest metric gain over all robots, not a fixed "robot 1". Decision:
  the pack does not jump to the goal in one plan. Each iteration the leader steps
  ``step_radius`` along its shortest path to the goal and the same DFS, rooted at
  the leader, chains the others behind it within R_c * (1 - margin); with V ~ 0
  everywhere the metric gain ties and the tie-break (shortest d) makes each robot
  trail its parent. So a long journey is a sequence of connected configurations of
  about one hop each, and ``leader_path`` carries the whole route for the recorder.
  When even the shortest hop cannot be followed (a corridor, a doorway), the pack moves
  as a convoy along the leader's trail, gathers, or walks back out of a tether
  (``planner/convoy.py``, issue #11) before it draws in.
* **Done**: no frontier goal is reachable at all (``"no reachable frontier"``), or every
  reachable one failed again after the blacklist was cleared on a map that has not changed
  since (``"every reachable frontier failed"``); the plan holds every robot.

Modes do not flap: a frontier goal is kept until it is explored, reached or failed, and
after it the DFS resumes only when its best candidate sees ``resume_gain``. K =
``stall_iterations``: an iteration whose known cells did not grow is stalled, and K in a
row hand the DFS over to Algorithm 3.

A frontier goal is dropped when its neighbourhood stops being frontier (explored on
the way), and counted as a failed attempt when the leader reaches it and the
frontier is still there, when it becomes unreachable, or when the leader's remaining
distance has not shrunk for ``stall_iterations`` iterations. ``blacklist_after``
failures blacklist it. Each of those paths ends in another goal or in "done", so a
pack that stops making progress changes mode instead of looping.

Admissible candidates are inside the map, clear of the inflated known obstacles,
``2 * radius + clearance`` from the targets already assigned, and reachable. Decision:
they must also be in plain sight of their circle's centre (the parent's new position,
or the start robot's current one) on the known map. Unknown space is optimistic, and
the unknown inside an obstacle whose near face the pack has seen looks like a perfect
all-unknown disc; without this rule the pack keeps aiming into obstacle interiors
round the back. It also keeps each planned radio link out of known obstacles.

A candidate must also be *trackable* (``planner/motion.py``): under the synchronous
schedule along its path (the trajectory stage's fallback) the robot stays within the
transit range R_c * (1 - transit_margin) of its parent's motion and keeps the spacing
from every robot already placed. With straight paths that is the paper's convexity argument plus no crossing;
with detours it is what keeps a detour from pulling a link apart.

A robot with no admissible candidate
first stays put if its parent's new position is within range, then tries circles of
2/3 and 1/3 of the link range, then points on its parent's path; if even that fails
the whole pack holds still this iteration, which keeps every link as it is.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from core.types import Point2D, Points2D
from planner.belief import BeliefMap
from planner.config import PackSpec, PlannerConfig, Ranges
from planner.convoy import ConvoyMove, best_chain, convoy_move, gather_move, path_joined, retreat_move
from planner.frontier import Blacklist, frontier_goals
from planner.gain import VisibilityGain, metric_gain
from planner.graph import edge_lengths, spanning_tree, tree_edges
from planner.interface import FRONTIER_FAILED, NO_REACHABLE_FRONTIER, PackPlan
from planner.motion import motion_admissible, synchronous_samples
from planner.paths import Roadmap, RoadmapCache, path_length, point_along
from planner.round import Round, Stuck, best, circle, samples_near_end, still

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

GOAL_REACHED = 1.0
"""The leader has reached its frontier goal within this distance [map units]."""

GOAL_FRONTIER_RADIUS = 2
"""A goal still counts as frontier while a frontier cell lies this close [cells]."""

PROGRESS = 0.5
"""The leader progresses when its remaining distance shrinks by this much [map units]."""

TETHER = 2.0
"""A pack counts as tethered when no path shorter than this many transit ranges joins its
groups: a wall between two linked robots, not a corner the path goes round."""

HISTORY = 40
"""How many past moves the pack remembers to walk back out of a tether [iterations]."""

LINK_TOLERANCE = 1e-6
"""Float slack of the tree-link assertion [map units]."""


class PackPlanner:
    """The paper's planner; keeps its mode, stall counter and blacklist between calls.

    Args:
        config: tuning.
        spec: the pack's ranges and robot radius.
    """

    name = "pack"

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        self.config = config
        self.spec = spec
        self.ranges = Ranges.of(config, spec)
        self.comm_model = spec.model()  # the disc needs no obstacles; issue 15's models will get the known ones
        self.blacklist = Blacklist(radius=spec.sensing_range / 4, limit=config.blacklist_after)
        self._stall = 0
        self._last_known: int | None = None
        self._goal: Point2D | None = None
        self._leader = 0
        self._goal_best = np.inf
        self._goal_stall = 0
        self._history: list[tuple[Points2D, list[Points2D], npt.NDArray[np.int64]]] = []
        self._retreated = False
        self.motion = "dfs"
        """How the last plan moves the pack: dfs, convoy, gather, retreat or chain (the paper's Algorithm 3)."""
        self._forgiven_at: int | None = None  # known cells when the blacklist was last cleared
        self._exhausted = False
        self._travelling = False  # in Algorithm 3 since the DFS last found enough gain
        self._roadmaps = RoadmapCache(self.ranges.inflation, spec.robot_radius, config.simplify_tolerance)

    @property
    def link_range(self) -> float:
        """R_c * (1 - margin): the longest link a plan contains [map units]."""
        return self.ranges.link_range

    @property
    def transit_range(self) -> float:
        """R_c * (1 - transit_margin): the longest a link may get while the pack moves [map units]."""
        return self.ranges.transit_range

    @property
    def step_radius(self) -> float:
        """Radius of the start robot's candidate circle and the leader's hop [map units]."""
        return self.ranges.step_radius

    @property
    def spacing(self) -> float:
        """Least distance between two targets: ``Ranges.min_separation`` [map units]."""
        return self.ranges.min_separation

    # ---- one iteration ----

    def plan(self, belief: BeliefMap, positions: Points2D) -> PackPlan:
        """Plan one iteration from ``(N, 2)`` current positions."""
        positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        self._count_stall(belief)
        roadmap = self.roadmap(belief)
        round_ = Round(
            belief,
            positions,
            roadmap,
            VisibilityGain(belief, self.spec.sensing_range),
            roadmap.distances_from(positions),
        )
        self._retreated = False
        self.motion = "dfs"
        plan = self._plan(round_)
        if plan.termination is None and still(plan, positions):
            plan = self._unstick(round_, plan)
        if not self._retreated and not still(plan, positions):  # a hold has nothing to undo
            self._history = [*self._history[-HISTORY + 1 :], (positions, list(plan.paths), plan.tree_edges)]
        return plan

    def _retreat(self, round_: Round) -> ConvoyMove | None:
        """Undo the latest move still on record (``convoy.retreat_move``), forgetting it."""
        if not self._history:
            return None
        earlier, paths, edges = self._history.pop()
        move = retreat_move(
            round_.positions, earlier, paths, self.transit_range, self.comm_model, self.spacing, edges
        )
        if move is None:
            self._history.clear()  # an older move does not start where the pack stands now
        self._retreated = move is not None
        return move

    def _plan(self, round_: Round) -> PackPlan:
        """The paper's iteration: Algorithms 1-2, or Algorithm 3 when they find nothing new."""
        if self._goal is not None:
            self._review_goal(round_)
        if self._goal is None:
            plan, best_visibility = self._dfs_plan(round_)
            # after a frontier goal the DFS resumes only on real gain (no flapping on scraps)
            enough = self.config.resume_gain if self._travelling else self.config.gain_threshold
            if best_visibility >= enough and self._stall < self.config.stall_iterations:
                self._travelling = False
                return plan
            self._travelling = True
            self._stall = 0
            round_.reset()
            if not self._choose_goal(round_):
                reason = FRONTIER_FAILED if self._exhausted else NO_REACHABLE_FRONTIER
                return self._hold(round_, 0, "done", reason)
        return self._frontier_plan(round_)

    def _unstick(self, round_: Round, held: PackPlan) -> PackPlan:
        """No robot would move: re-run the DFS from every other start robot in turn, then
        from every robot staying where it is while the others move.

        A pack can wedge itself, typically with a robot standing inside a known
        obstacle's inflation that nobody can lead out. Rooted at that robot the DFS
        lets it move first. If no root helps, the pack holds (and the stall counter
        and the blacklist move it on to another goal, or to "done").
        """
        tried = held.start_robot
        robots = range(len(round_.positions))
        # every other start robot moving as usual, then every start robot staying put
        attempts = [(root, HOP_FRACTIONS) for root in robots if root != tried] + [(root, (0.0,)) for root in robots]
        for root, fractions in attempts:
            plan, _ = self._dfs_plan(round_, start=root, fractions=fractions)
            if not still(plan, round_.positions):
                self.motion = "unstick"
                # a fallback motion: the planner stays in the mode it is in
                return replace(plan, mode=held.mode, frontier_goal=held.frontier_goal, leader_path=held.leader_path)
        return held

    def roadmap(self, belief: BeliefMap) -> Roadmap:
        """The roadmap of ``belief``'s known obstacles, reused while they do not change."""
        return self._roadmaps(belief)

    def _count_stall(self, belief: BeliefMap) -> None:
        """Count the iterations in a row in which the known cells did not grow (K =
        ``stall_iterations`` of them hand the DFS over to Algorithm 3).

        A stricter rule (growth below ``gain_threshold`` of a sensor disc counted as a
        stall) was tried and wedged 14 robots on paper-dense at 0.765 coverage: a large
        pack's DFS often sees only a few new cells per iteration while it still makes
        progress, and handing it over to Algorithm 3 that early kept it from finishing."""
        known = int(np.count_nonzero(belief.known))
        grew = self._last_known is None or known > self._last_known
        self._stall = 0 if grew else self._stall + 1
        self._last_known = known

    # ---- Algorithms 1 and 2 ----

    def _dfs_plan(
        self, round_: Round, start: int | None = None, fractions: tuple[float, ...] = HOP_FRACTIONS
    ) -> tuple[PackPlan, float]:
        """Algorithm 1 (start robot) then Algorithm 2 (DFS); also the best V seen.

        If the DFS cannot place every robot, the start robot's circle shrinks
        (``HOP_FRACTIONS``) before the pack holds still.
        """
        # Algorithm 1: the start robot (largest visibility gain where it stands, in the paper)
        if start is None:
            start = self._start_robot(round_)
        best_visibility = 0.0
        for fraction in fractions:
            round_.reset()
            candidates = circle(round_.positions[start], self.step_radius * fraction, self.config.angles)
            visibility = round_.gain(candidates)
            distance, via = round_.distances.to(start, candidates)
            admissible = (
                round_.roadmap.is_clear(candidates)
                & np.isfinite(distance)
                & self._in_sight(round_, round_.positions[start], candidates)
            )
            round_.record(start, candidates, visibility, visibility, admissible)
            if admissible.any():
                chosen = best(visibility, distance, admissible)
                round_.assign(start, candidates[chosen], round_.distances.path(start, candidates[chosen], via[chosen]))
            else:
                round_.assign(start, round_.positions[start], round_.paths[start])
            plan = self._tree_plan(round_, start, "dfs")
            best_visibility = max(best_visibility, round_.best_visibility())
            if plan is not None:
                return plan, best_visibility
        return self._contract(round_, start, "dfs"), best_visibility

    def _start_robot(self, round_: Round) -> int:
        """Algorithm 1's start robot: the largest visibility gain where it stands (the paper),
        or with ``start_robot = "max-degree"`` the most neighbours within the link range."""
        gains = round_.gain(round_.positions)
        if self.config.start_robot == "max-gain":
            return int(np.argmax(gains))
        gaps = np.linalg.norm(round_.positions[:, None] - round_.positions[None], axis=2)
        degree = np.count_nonzero(gaps <= self.link_range, axis=1) - 1
        return int(np.lexsort((-gains, -degree))[0])

    def _tree_plan(self, round_: Round, root: int, mode: str, **debug: Debug) -> PackPlan | None:
        """Place every robot but ``root`` by the DFS of Algorithm 2 and package the plan.

        Returns None when some robot has no position that keeps the tree connected.
        """
        order, parent = spanning_tree(round_.positions, root, self.link_range, self.comm_model)
        round_.following = mode == "frontier"
        parent = parent.copy()
        for child in order[1:]:
            adopted = self._place_under_any(round_, int(child), int(parent[child]))
            if adopted is None:
                return None
            parent[child] = adopted
        return self._package(round_, root, mode, None, tree_edges(order, parent), self.link_range, **debug)

    def _contract(self, round_: Round, root: int, mode: str, **debug: Debug) -> PackPlan:
        """The pack draws in: ``root`` stays, every other robot moves along its shortest path
        toward its parent's new position until ``CONTRACT_GAP`` short of it (or stays).

        Used when no hop can be followed, typically a pack stretched link by link through
        clutter: a compact pack can move again next iteration. Holds if even this fails.
        """
        round_.reset()
        here = round_.positions
        round_.assign(root, here[root], here[root][None].copy())
        order, parent = spanning_tree(here, root, self.link_range, self.comm_model)
        longest = self.link_range
        for child in (int(c) for c in order[1:]):
            round_.parent[child] = int(parent[child])
            goal = round_.targets[parent[child]]
            # a link that is already longer (tracking error) may stay as long, not grow
            limit = max(self.link_range, float(np.linalg.norm(here[child] - here[parent[child]])))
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
                # keep clear of the robots still to be placed too: they may have to stay
                clear_of_waiting = np.all(np.linalg.norm(here[waiting] - spot, axis=1) >= self.spacing)
                if (
                    np.linalg.norm(spot - goal) <= limit
                    and self._spaced(round_, spot[None])[0]
                    and (clear_of_waiting or spot_path is stay[1])
                    and self._trackable(round_, child, spot_path, strict)
                ):
                    round_.assign(child, spot, spot_path)
                    longest = max(longest, float(np.linalg.norm(spot - goal)))
                    break
            else:
                return self._hold(round_, root, mode, None)
        return self._package(round_, root, mode, None, tree_edges(order, parent), longest, **debug)

    def _place_under_any(self, round_: Round, child: int, parent: int) -> int | None:
        """Place ``child`` under its DFS parent or, failing that, under another placed robot
        within the link range of it now (nearest first); return the parent used, or None."""
        here = round_.positions[child]
        placed = np.flatnonzero(round_.assigned)
        gaps = np.linalg.norm(round_.positions[placed] - here, axis=1)
        others = [int(p) for p in placed[np.argsort(gaps)] if p != parent and gaps[placed == p][0] <= self.link_range]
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
        candidates = circle(centre, self.link_range, self.config.angles)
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
            and self._spaced(round_, here[None])[0]
            and self._trackable(round_, robot, here[None])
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
        metric = metric_gain(visibility, distance)
        admissible = round_.roadmap.is_clear(candidates) & np.isfinite(distance) & self._spaced(round_, candidates)
        if anchor is not None:
            admissible &= self._in_sight(round_, anchor, candidates)
        paths: dict[int, Points2D] = {}
        for index in np.flatnonzero(admissible):
            paths[int(index)] = round_.distances.path(robot, candidates[index], via[index])
            admissible[index] = self._trackable(round_, robot, paths[int(index)])
        if record:
            round_.record(robot, candidates, visibility, metric, admissible)
        if not admissible.any():
            return False
        chosen = best(metric, distance, admissible)
        round_.assign(robot, candidates[chosen], paths[chosen])
        return True

    def _trackable(self, round_: Round, robot: int, path: Points2D, strict: bool = True) -> bool:
        """Whether the synchronous schedule along ``path`` keeps ``robot``'s parent link
        (and, when ``strict``, its spacing from every robot already placed)."""
        parent = round_.parent.get(robot)
        placed = [round_.motions[j] for j in np.flatnonzero(round_.assigned).tolist() if j != robot] if strict else []
        return motion_admissible(
            synchronous_samples(path),
            round_.motions[parent] if parent is not None else None,
            placed,
            self.transit_range,
            self.spacing,
            self.comm_model,
        )

    def _in_sight(self, round_: Round, anchor: Point2D, points: Points2D) -> npt.NDArray[np.bool_]:
        """``(M,)`` True where the straight segment anchor -> point misses the inflated known obstacles."""
        start = round_.roadmap.escape(np.asarray(anchor, dtype=np.float64)[None])
        return round_.roadmap.segments_clear(np.repeat(start, len(points), axis=0), points)

    def _spaced(self, round_: Round, points: Points2D) -> npt.NDArray[np.bool_]:
        """``(M,)`` True where a point keeps ``spacing`` from every target assigned so far."""
        taken = round_.targets[round_.assigned]
        if len(taken) == 0:
            return np.ones(len(points), dtype=bool)
        gaps = np.linalg.norm(points[:, None, :] - taken[None], axis=2)
        return np.all(gaps >= self.spacing, axis=1)

    # ---- Algorithm 3 ----

    def _choose_goal(self, round_: Round) -> bool:
        """Pick the (robot, frontier goal) pair with the largest metric gain; False if none is reachable."""
        goals = frontier_goals(round_.belief, round_.roadmap, self.spec.sensing_range, self.config.min_frontier_cells)
        points = goals.points
        if len(points) == 0:
            return False
        visibility = round_.gain(points)
        distance, _ = round_.distances.to_all(points)  # (N, G)
        metric = metric_gain(visibility[None, :], distance)
        reachable = np.isfinite(distance)
        if not reachable.any():
            return False  # the one honest "no reachable frontier": none is reachable at all
        allowed = reachable & self.blacklist.allowed(points)[None, :]
        if allowed.any():
            reachable = allowed
        elif self._last_known != self._forgiven_at:
            # every reachable goal failed before; the map has changed since, so try them again
            self.blacklist = Blacklist(radius=self.blacklist.radius, limit=self.blacklist.limit)
            self._forgiven_at = self._last_known
        else:
            self._exhausted = True  # failed again on an unchanged map: say so, not "no reachable"
            return False
        flat = best(metric.ravel(), distance.ravel(), reachable.ravel())
        leader, goal = np.unravel_index(flat, distance.shape)
        self._leader, self._goal = int(leader), points[goal].copy()
        self._goal_best, self._goal_stall = float(distance[leader, goal]), 0
        round_.record(self._leader, points, visibility, metric[leader], reachable[leader])
        return True

    def _review_goal(self, round_: Round) -> None:
        """Drop the frontier goal when it is explored, reached, unreachable or stalled."""
        assert self._goal is not None
        remaining = float(round_.distances.to(self._leader, self._goal)[0][0])
        rows, cols = np.floor(self._goal[::-1]).astype(int)
        near = round_.belief.frontier_mask()[
            max(rows - GOAL_FRONTIER_RADIUS, 0) : rows + GOAL_FRONTIER_RADIUS + 1,
            max(cols - GOAL_FRONTIER_RADIUS, 0) : cols + GOAL_FRONTIER_RADIUS + 1,
        ]
        if not near.any():
            self._goal = None  # explored on the way: a success
            return
        if remaining < self._goal_best - PROGRESS:
            self._goal_best, self._goal_stall = remaining, 0
        else:
            self._goal_stall += 1
        failed = (
            remaining <= GOAL_REACHED
            or not np.isfinite(remaining)
            or self._goal_stall >= self.config.stall_iterations
        )
        if failed:
            self.blacklist.fail(self._goal)
            self._goal = None

    def _frontier_plan(self, round_: Round) -> PackPlan:
        """The leader hops along its shortest path to the goal; the DFS chains the rest behind it.

        A hop the others cannot follow is shortened (``HOP_FRACTIONS``). If even the shortest
        cannot be followed (a corridor, a doorway), the pack moves as a convoy along the
        leader's trail (``planner/convoy.py``), gathers, or walks back out of a tether,
        before it draws in.
        """
        assert self._goal is not None
        leader = self._leader
        distance, via = round_.distances.to(leader, self._goal)
        route = round_.distances.path(leader, self._goal, int(via[0]))
        debug = {"frontier_goal": self._goal.copy(), "leader_path": route}
        # the paper's chain while it gets the leader closer; the convoy first once it does not
        convoy_first = self.config.follow == "convoy" and self._goal_stall > 0
        if not convoy_first:
            plan = self._chain_plan(round_, leader, route, debug)
            if plan is not None:
                return plan
        if self.config.follow == "convoy":
            # path gaps up to the transit range: a link is never longer than its gap (convoy.py)
            chain = best_chain(round_.positions, round_.distances, leader, self._goal, self.transit_range)
            move = convoy_move(chain, self.step_radius, self.spacing, round_.positions)
            if move is not None and chain.order[0] != leader:  # another head strings them all
                self._leader = leader = chain.order[0]
                self._goal_best, self._goal_stall = path_length(chain.trails[0]), 0
                debug["leader_path"] = chain.trails[0]
            self.motion = "convoy"
            if move is None:
                move = gather_move(round_.positions, round_.distances, leader, self.transit_range, self.spacing)
                self.motion = "gather"
            if move is not None:
                return self._package_move(round_, leader, move, debug)
            # No chain and no gather. If a robot is linked through a wall it cannot walk round
            # (no path within TETHER times the transit range), walk the last moves back.
            joined = path_joined(round_.positions, round_.distances, TETHER * self.transit_range)
            move = None if joined else self._retreat(round_)
            if move is not None:
                self.motion = "retreat"
                return self._package_move(round_, leader, move, debug)
        if convoy_first:
            plan = self._chain_plan(round_, leader, route, debug)
            if plan is not None:
                return plan
        return self._contract(round_, leader, "frontier", **debug)

    def _chain_plan(
        self, round_: Round, leader: int, route: Points2D, debug: dict[str, Debug]
    ) -> PackPlan | None:
        """Algorithm 3 as the paper: the leader hops (``HOP_FRACTIONS``), the DFS chains the rest."""
        self.motion = "chain"
        for fraction in HOP_FRACTIONS:
            round_.reset()
            hop, hop_path = point_along(route, self.step_radius * fraction)
            round_.assign(leader, hop, hop_path)
            plan = self._tree_plan(round_, leader, "frontier", **debug)
            if plan is not None:
                return plan
        return None

    # ---- packaging ----

    def _package_move(self, round_: Round, leader: int, move: ConvoyMove, debug: dict[str, Debug]) -> PackPlan:
        """A convoy, gather or retreat move as a plan; its links may be as long as the transit range
        (``link_range`` then says how long, at the start and at the targets)."""
        round_.reset()
        round_.targets, round_.paths = move.targets, move.paths
        # the move holds each link within its path gap: no longer than at either end
        longest = max(
            float(edge_lengths(move.targets, move.edges).max(initial=0.0)),
            float(edge_lengths(round_.positions, move.edges).max(initial=0.0)),
        )
        return self._package(round_, leader, "frontier", None, move.edges, max(longest, self.link_range), **debug)

    def _hold(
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
        round_.targets = round_.positions.copy()
        round_.paths = [position[None].copy() for position in round_.positions]
        longest = float(edge_lengths(round_.positions, edges).max(initial=0.0))
        return self._package(round_, root, mode, termination, edges, max(self.link_range, longest))

    def _package(
        self,
        round_: Round,
        root: int,
        mode: str,
        termination: str | None,
        edges: np.ndarray,
        link_range: float,
        frontier_goal: Point2D | None = None,
        leader_path: Points2D | None = None,
    ) -> PackPlan:
        lengths = edge_lengths(round_.targets, edges)
        if np.any(lengths > link_range + LINK_TOLERANCE):
            raise AssertionError(f"tree link of {lengths.max():.6g} exceeds the link range {link_range:.6g}")
        has_candidates = bool(round_.candidates)
        return PackPlan(
            targets=round_.targets.copy(),
            paths=list(round_.paths),
            tree_edges=np.asarray(edges, dtype=np.int64).reshape(-1, 2),
            mode=mode,
            termination=termination,
            link_range=float(link_range),
            start_robot=root,
            candidates=np.concatenate(round_.candidates) if has_candidates else np.empty((0, 2)),
            candidate_visibility=np.concatenate(round_.visibility) if has_candidates else np.empty(0),
            candidate_metric=np.concatenate(round_.metric) if has_candidates else np.empty(0),
            candidate_robot=np.concatenate(round_.robot) if has_candidates else np.empty(0, dtype=np.int64),
            candidate_admissible=np.concatenate(round_.admissible) if has_candidates else np.empty(0, dtype=bool),
            frontier_goal=frontier_goal,
            leader_path=leader_path,
        )
