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
  as a convoy along the leader's trail, gathers, merges its path groups (robots linked
  through a wall walk round to the others, keeping one radio bridge), or walks back out of
  a tether (``planner/convoy.py``, issue #11) before it draws in.
* **Done**: no frontier goal is reachable at all (``"no reachable frontier"``), or every
  reachable one failed again after the blacklist was cleared on a map that has not changed
  since (``"every reachable frontier failed"``); the plan holds every robot.

Modes do not flap: a frontier goal is kept until it is explored, reached or failed; after
an explored one the DFS resumes only when its best candidate sees ``resume_gain``, and after
a failed one the next goal is chosen at once. K = ``stall_iterations``: an iteration whose
known cells did not grow is stalled, and K in a row hand the DFS over to Algorithm 3.

**No futile plan (issue #11).** Since the known cells last grew, the planner never proposes
a move it already made from the same place (``REPEAT``), nor a plan that moves nobody: it
escalates instead (``_escalate``: the frontier goal counts a failure and another is chosen,
or the DFS hands over to Algorithm 3 at once) and plans again, up to ``REPLANS`` times,
then holds. *Why this is live:* with the map and the positions unchanged the planner's
inputs are the same, so a repeated move can only lead where it led before; a refused
plan (the trajectory stage halted, nobody moved) is the one-step case, and a move and the
retreat that undoes it the two-step one. Each escalation spends one failed attempt of a
goal, goals are finite and blacklisted after ``blacklist_after`` failures, and a blacklist
that holds every reachable goal ends the run honestly (``"every reachable frontier
failed"``) unless the map grows meanwhile, which clears the memory of moves. So a pack
either learns something new or ends, instead of cycling. What it does not prove: that a
reachable frontier is always *reached* (a goal may be given up when only a longer detour,
which no move of this planner proposes, would get the pack through).

**No repeated move (issue #11, opt-in: ``refuse_repeats``).** The narrower rule:
since the known cells last grew by ``gain_threshold`` of a sensor disc, a move already made
from the same place is replaced by a walk further back, else by one escalation, else by a
hold (``_unrepeated`` argues it); holds and the creeping plans that move nobody
``MIN_STEP`` are left to ``_unstick`` and the K rule. It is what ended the forward-move /
retreat cycles of the office soak draws without failing up to five goals an iteration.

A frontier goal is dropped when its neighbourhood stops being frontier (explored on
the way), and counted as a failed attempt when the leader reaches it and the
frontier is still there, when it becomes unreachable, or when the leader's remaining
distance has not shrunk for ``stall_iterations`` iterations. ``blacklist_after``
failures blacklist it. Each of those paths ends in another goal or in "done", so a
pack that stops making progress changes mode instead of looping.

The placement itself (admissible candidates, trackable motions, the fallbacks of a
robot with no candidate, holding) is ``planner/placement.py``; the frontier goal's
choice and review are ``planner/goal.py``.

**External nodes** (``plan(..., external_nodes)``: a base station, ``core/nodes.py``)
join the round as vertices after the robots whose targets are where they stand
(``planner/placement.py`` says how the DFS treats them). They are never Algorithm 3's
leader, and the convoy, gather and retreat moves (which move every vertex) are not used
while there are any: the pack follows its leader by the paper's chain. The plan handed
back holds the robots only; its links to the nodes are ``PackPlan.external_edges``.
Safety: every link to a node passes the same link-range check as the others, with the
node where it stands, and a plan in which a node moved raises. Liveness is argued as
without nodes: a pack that cannot move holds (keeping every link, the nodes' too), and
the stall counter and the blacklist move it on to another goal or to "done".

**Moving nodes** (issue #16: a base on a schedule, which is a known plan, not sensing).
The round places a moving node where it will be at the end of the move's horizon
(``ExternalNode.planned_position``), so every link to it is within the link range at the
targets *then*; the trajectory stage keeps each of those links within the transit range
at every instant of the move, with the node on its schedule (``trajopt.NodeMotion``).
When the pack cannot both explore and keep up, the DFS from the node places the robots
around where the node will be: the pack follows the base (the plan is rooted at the
node, ``start_robot`` None).

**Reconnect first.** When the network (robots and nodes, where they stand now) is split,
which only a scripted fault does (a failed relay, a drop of R_c), the plan is the
reconnect move of ``planner/reconnect.py`` until it is whole again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from core.comm import CommModel
from core.nodes import ExternalNode, node_positions
from core.types import Points2D
from planner.belief import BeliefMap
from planner.config import PackSpec, PlannerConfig
from planner.convoy import (
    MIN_STEP,
    ConvoyMove,
    best_chain,
    convoy_move,
    gather_move,
    merge_move,
    path_joined,
    retreat_move,
)
from planner.frontier import Blacklist
from planner.gain import VisibilityGain
from planner.goal import FrontierGoal
from planner.interface import FRONTIER_FAILED, NO_REACHABLE_FRONTIER, PackPlan, planned_node_positions
from planner.motion import links_hold
from planner.paths import Roadmap, RoadmapCache, path_length, point_along
from planner.placement import HOP_FRACTIONS, Debug, Placement
from planner.reconnect import reconnect_plan
from planner.round import Round, separated, still

TETHER = 2.0
"""A pack counts as tethered when no path shorter than this many transit ranges joins its
groups: a wall between two linked robots, not a corner the path goes round."""

HISTORY = 40
"""How many past moves the pack remembers to walk back out of a tether [iterations]."""

REPEAT = 1.0
"""Two moves are the same when every robot's start and target are this close [map units]
(a few times the tracking error of a robot that followed its trajectory)."""

REPLANS = 4
"""How many times one call plans again after a futile plan (``_futile``), before it holds."""


class PackPlanner:
    """The paper's planner; keeps its mode, stall counter and frontier goal between calls.

    Args:
        config: tuning.
        spec: the pack's ranges and robot radius.
    """

    name = "pack"

    def __init__(self, config: PlannerConfig, spec: PackSpec) -> None:
        self.config = config
        self.spec = spec
        self.placement = Placement(config, spec)
        self.goal = FrontierGoal(config, spec)
        self._stall = 0
        self._last_known: int | None = None
        self._memory_known = 0  # known cells when the move memory was last cleared (refuse_repeats)
        self._history: list[tuple[Points2D, list[Points2D], npt.NDArray[np.int64]]] = []
        self._retreated = False
        self._moves: list[tuple[Points2D, Points2D]] = []  # (starts, targets) since the known cells grew
        self.motion = "dfs"
        """How the last plan moves the pack: dfs, convoy, gather, retreat or chain (the paper's Algorithm 3)."""
        self._travelling = False  # in Algorithm 3 since the DFS last found enough gain
        self._roadmaps = RoadmapCache(self.placement.ranges.inflation, spec.robot_radius, config.simplify_tolerance)

    @property
    def link_range(self) -> float:
        """R_c * (1 - margin): the longest link a plan contains [map units]."""
        return self.placement.link_range

    @property
    def transit_range(self) -> float:
        """R_c * (1 - transit_margin): the longest a link may get while the pack moves [map units]."""
        return self.placement.transit_range

    @property
    def step_radius(self) -> float:
        """Radius of the start robot's candidate circle and the leader's hop [map units]."""
        return self.placement.step_radius

    @property
    def min_separation(self) -> float:
        """``Ranges.min_separation``: the least distance between two targets [map units]."""
        return self.placement.min_separation

    @property
    def comm_model(self) -> CommModel:
        """The comm model the plan's links are judged by."""
        return self.placement.comm_model

    @property
    def blacklist(self) -> Blacklist:
        """The frontier goals that failed ``blacklist_after`` times."""
        return self.goal.blacklist

    # ---- one iteration ----

    def plan(
        self, belief: BeliefMap, positions: Points2D, external_nodes: Sequence[ExternalNode] = ()
    ) -> PackPlan:
        """Plan one iteration from ``(N, 2)`` current positions, keeping linked to ``external_nodes``.

        A moving node is placed where it will be at the end of its horizon (module docstring).
        """
        positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        nodes = planned_node_positions(external_nodes)
        vertices = np.vstack([positions, nodes]) if len(nodes) else positions  # the nodes where they will be
        current = np.vstack([positions, node_positions(external_nodes)]) if len(nodes) else positions
        self._count_stall(belief)
        if not self.placement.comm_model.convex:  # a wall-aware model: judged on what the pack knows now
            self.placement.comm_model = self.spec.belief_model(belief.cells)
        roadmap = self.roadmap(belief)
        moving = any(not node.fixed for node in external_nodes)
        round_ = Round(
            belief,
            current if moving else vertices,
            roadmap,
            VisibilityGain(belief, self.spec.sensing_range),
            roadmap.distances_from(current if moving else vertices),
            node_count=len(nodes),
            node_targets=nodes if moving else None,
        )
        reconnect = reconnect_plan(self.placement, round_, current)
        if reconnect is not None and not still(reconnect, vertices):  # a held reconnect explores instead
            self.motion = "reconnect"
            return _robots_only(reconnect, vertices, len(positions)) if len(nodes) else reconnect
        plan = self._plan_once(round_)
        if self.config.refuse_repeats and not self.config.refuse_futile:
            plan = self._unrepeated(round_, plan)
        for _ in range(REPLANS if self.config.refuse_futile else 0):
            if not self._futile(vertices, plan):
                break
            self._escalate()
            plan = self._plan_once(round_)
        else:
            if self.config.refuse_futile and self._futile(vertices, plan) and not still(plan, vertices):
                self.motion = "hold"
                plan = self.placement.hold(round_, 0, plan.mode, None)
        refuse = self.config.refuse_futile
        if refuse and plan.termination is None and not separated(plan.targets, vertices, self.min_separation):
            self.motion = "hold"  # never hand the trajectory stage targets it would refuse
            plan = self.placement.hold(round_, 0, plan.mode, None)
        if (refuse or self.config.refuse_repeats) and not still(plan, vertices):  # only these rules read the moves
            self._moves.append((vertices.copy(), plan.targets.copy()))
        if not len(nodes) and not self._retreated and not still(plan, positions):  # a hold has nothing to undo
            self._history = [*self._history[-HISTORY + 1 :], (positions, list(plan.paths), plan.tree_edges)]
        return _robots_only(plan, vertices, len(positions)) if len(nodes) else plan

    def _plan_once(self, round_: Round) -> PackPlan:
        """One attempt: Algorithms 1-3, then ``_unstick`` if nobody would move."""
        self._retreated = False
        self.motion = "dfs"
        plan = self._plan(round_)
        if plan.termination is None and (
            still(plan, round_.settled) or self._creeps(plan, round_.settled[: len(plan.targets)])
        ):
            plan = self._unstick(round_, plan)
        return plan

    @property
    def _issue11(self) -> bool:
        """Whether one of issue 11's opt-in rules is on (they add the merge move and skip tiny
        moves in the retreat; without them the planner is exactly the one before)."""
        return self.config.refuse_repeats or self.config.refuse_futile

    def _creeps(self, plan: PackPlan, positions: Points2D) -> bool:
        """With ``refuse_repeats``: True when no robot of ``plan`` moves ``MIN_STEP`` (a creep that
        sees nothing new but, once in a while one cell, keeps the K rule from ever counting to K)."""
        if not self.config.refuse_repeats or self.config.refuse_futile:
            return False
        return bool(np.all(np.linalg.norm(plan.targets - positions, axis=1) < MIN_STEP))

    def _unrepeated(self, round_: Round, plan: PackPlan) -> PackPlan:
        """``plan``, or instead of a move already made from here (``_repeats``) a walk further back,
        else one escalation and a fresh plan, else a hold (the ``refuse_repeats`` rule).

        **Liveness.** The forward moves and the retreats that undid them were the cycle that
        kept 19 of 28 office soak draws at the iteration limit: a chain hop (or an ``_unstick``
        DFS) walks the pack into a tether, the retreat walks it back, the same hop follows, and
        the stall counter fails goal after goal without anything else happening. With the map
        unchanged a repeated move can only lead where it led before, so it is replaced:

        1. by the retreat (``_retreat``): the moves that brought the pack here are popped one by
           one and each was a connected, collision-free motion, so successive repeats walk the
           pack further back, at most ``HISTORY`` moves, instead of back and forth;
        2. with nothing left to walk back, by one escalation (the goal counts one failure, or
           the DFS hands over to Algorithm 3) and one fresh plan; at most one per iteration, so
           the blacklist fills no faster than the pack can look for a way round;
        3. if that repeats too, by a hold: the K rule then fails the goal after K iterations.

        Every step either moves the pack somewhere it has not moved from since the map last
        grew or spends one of finitely many goal attempts, so the pack cannot cycle: it learns
        something new (which clears the memory) or ends honestly (``goal.py``).
        """
        vertices = round_.positions
        if plan.termination is not None or not self._repeats(vertices, plan):
            return plan
        move = None if round_.node_count else self._retreat(round_)
        if move is not None:
            leader = plan.start_robot if plan.start_robot is not None else 0
            debug = {k: v for k, v in (("frontier_goal", plan.frontier_goal), ("leader_path", plan.leader_path))
                     if v is not None}  # fmt: skip
            back = replace(self.placement.package_move(round_, leader, move, debug), mode=plan.mode)
            if not self._repeats(vertices, back):
                self.motion = "retreat"
                return back
        self._escalate()
        plan = self._plan_once(round_)
        if plan.termination is not None or not self._repeats(vertices, plan):
            return plan
        self.motion = "hold"
        return self.placement.hold(round_, 0, plan.mode, None)

    def _futile(self, vertices: Points2D, plan: PackPlan) -> bool:
        """True when ``plan`` cannot help: a repeated move (``_repeats``), or no motion at all.

        A hold scans nothing new, so the next call would see the same map and positions and
        hold again: with a frontier goal the goal fails at once (not after K held iterations)
        and the next goal is tried; in DFS mode the stall rule hands over to Algorithm 3 at once.
        """
        if plan.termination is not None:
            return False
        if still(plan, vertices):
            return self.goal.point is not None or self._stall < self.config.stall_iterations
        return self._repeats(vertices, plan)

    def _repeats(self, vertices: Points2D, plan: PackPlan) -> bool:
        """True when ``plan`` is a move already made from here since the known cells last grew.

        **Liveness.** The belief has not changed since then and the pack stands where it stood,
        so the move can only lead where it led before, and the pack would cycle (a move the
        trajectory stage refused, a chain hop and the retreat that undoes it, ...).
        """
        if still(plan, vertices):
            return False
        return any(
            np.abs(start - vertices).max() <= REPEAT and np.abs(end - plan.targets).max() <= REPEAT
            for start, end in self._moves
        )

    def _escalate(self) -> None:
        """The next plan must differ: the frontier goal counts one failure and is given up (the
        next attempt chooses another, or the same one until it is blacklisted, and the
        blacklist ends in "done"); in DFS mode the stall rule hands over to Algorithm 3."""
        if self.goal.point is not None:
            self.goal.fail()
        else:
            self._stall = self.config.stall_iterations

    def _retreat(self, round_: Round) -> ConvoyMove | None:
        """Undo the latest move still on record (``convoy.retreat_move``), forgetting it."""
        # a move of less than MIN_STEP has nothing to walk back: skip it (retreat_move would
        # refuse it, and the older moves behind it would be forgotten)
        while self._issue11 and self._history and all(path_length(p) < MIN_STEP for p in self._history[-1][1]):
            self._history.pop()
        if not self._history:
            return None
        earlier, paths, edges = self._history.pop()
        move = retreat_move(
            round_.positions, earlier, paths, self.transit_range, self.comm_model, self.min_separation, edges,
            restore_gaps=not self.config.refuse_futile,
        )
        move = self._holding(move)
        if move is None:
            self._history.clear()  # an older move does not start where the pack stands now
        self._retreated = move is not None
        return move

    def _holding(self, move: ConvoyMove | None) -> ConvoyMove | None:
        """``move`` if each of its links holds under the comm model all the way (``links_hold``;
        always, for the disc: the moves argue their own distance bound), else None."""
        if move is None or links_hold(move.paths, move.edges, self.comm_model):
            return move
        return None

    def _plan(self, round_: Round) -> PackPlan:
        """The paper's iteration: Algorithms 1-2, or Algorithm 3 when they find nothing new."""
        if self.goal.point is not None:
            self.goal.review(round_)
        if self.goal.point is None:
            # after a failed goal the next goal is chosen at once: the DFS that led to the
            # frontier mode would only lead back to it (no dfs/frontier flapping)
            if not (self.config.refuse_futile and self.goal.failed and self._travelling):
                plan, best_visibility = self.placement.dfs_plan(round_)
                # after a frontier goal the DFS resumes only on real gain (no flapping on scraps)
                enough = self.config.resume_gain if self._travelling else self.config.gain_threshold
                if best_visibility >= enough and self._stall < self.config.stall_iterations:
                    self._travelling = False
                    return plan
            self._travelling = True
            self._stall = 0
            round_.reset()
            if not self.goal.choose(round_, self._last_known):
                reason = FRONTIER_FAILED if self.goal.exhausted else NO_REACHABLE_FRONTIER
                return self.placement.hold(round_, 0, "done", reason)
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
            plan, _ = self.placement.dfs_plan(round_, start=root, fractions=fractions)
            if not still(plan, round_.settled):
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
        if self.config.refuse_repeats and not self.config.refuse_futile:
            # the move memory outlives growth below what the DFS counts as gain (a few cells seen
            # past a corner as the pack creeps): such a map leads a repeated move where it led before
            disc = np.pi * self.spec.sensing_range**2
            if self._last_known is None or known - self._memory_known >= self.config.gain_threshold * disc:
                self._moves.clear()
                self._memory_known = known
        elif grew:
            self._moves.clear()  # a changed map may make an old move lead somewhere new
        self._last_known = known

    # ---- Algorithm 3 ----

    def _frontier_plan(self, round_: Round) -> PackPlan:
        """The leader hops along its shortest path to the goal; the DFS chains the rest behind it.

        A hop the others cannot follow is shortened (``HOP_FRACTIONS``). If even the shortest
        cannot be followed (a corridor, a doorway), the pack moves as a convoy along the
        leader's trail (``planner/convoy.py``), gathers, or walks back out of a tether,
        before it draws in. With external nodes it only draws in: those moves move every vertex.
        """
        goal = self.goal
        assert goal.point is not None
        leader = goal.leader
        distance, via = round_.distances.to(leader, goal.point)
        route = round_.distances.path(leader, goal.point, int(via[0]))
        debug = {"frontier_goal": goal.point.copy(), "leader_path": route}
        convoy = self.config.follow == "convoy" and not round_.node_count
        # the paper's chain while it gets the leader closer; the convoy first once it does not
        convoy_first = convoy and goal.stall > 0
        if not convoy_first:
            plan = self._chain_plan(round_, leader, route, debug)
            if plan is not None:
                return plan
        if convoy:
            # path gaps up to the transit range: a link is never longer than its gap (convoy.py)
            chain = best_chain(round_.positions, round_.distances, leader, goal.point, self.transit_range)
            move = self._holding(convoy_move(chain, self.step_radius, self.min_separation, round_.positions))
            if move is not None and chain.order[0] != leader:  # another head strings them all
                goal.leader = leader = chain.order[0]
                goal.best, goal.stall = path_length(chain.trails[0]), 0
                debug["leader_path"] = chain.trails[0]
            self.motion = "convoy"
            if move is None:
                move = self._holding(
                    gather_move(round_.positions, round_.distances, leader, self.transit_range, self.min_separation)
                )
                self.motion = "gather"
            if move is None and self._issue11:  # linked by radio, split by paths: one group walks to another
                move = merge_move(round_.positions, round_.distances, self.transit_range, self.step_radius,
                                  self.min_separation, self.comm_model)  # fmt: skip
                self.motion = "merge"
            if move is not None:
                return self.placement.package_move(round_, leader, move, debug)
            if not self.config.refuse_futile:
                # No chain and no gather. If a robot is linked through a wall it cannot walk round
                # (no path within TETHER times the transit range), walk the last moves back.
                joined = path_joined(round_.positions, round_.distances, TETHER * self.transit_range)
                move = None if joined else self._retreat(round_)
                if move is not None:
                    self.motion = "retreat"
                    return self.placement.package_move(round_, leader, move, debug)
        if convoy_first:
            plan = self._chain_plan(round_, leader, route, debug)
            if plan is not None:
                return plan
        if not self.config.refuse_futile:
            return self.placement.contract(round_, leader, "frontier", **debug)
        # refuse_futile: nothing moves the pack forward. If a robot is linked through a wall it cannot walk
        # round (no path within TETHER times the transit range), walk the last moves back;
        # otherwise draw in, and walk back only if that moves nobody either. Only now: a
        # retreat from where the chain can still hop would be undone by that hop on the next
        # iteration (a two-iteration cycle that wedged the office of issue #11). A retreat
        # that leads back to a place the pack already moved on from is refused as a repeat
        # (``_repeats``), so walking back and forth cannot cycle either.
        joined = not convoy or path_joined(round_.positions, round_.distances, TETHER * self.transit_range)
        if not joined and (move := self._retreat(round_)) is not None:
            self.motion = "retreat"
            return self.placement.package_move(round_, leader, move, debug)
        plan = self.placement.contract(round_, leader, "frontier", **debug)
        if convoy and joined and still(plan, round_.positions) and (move := self._retreat(round_)) is not None:
            self.motion = "retreat"
            return self.placement.package_move(round_, leader, move, debug)
        self.motion = "contract"
        return plan

    def _chain_plan(
        self, round_: Round, leader: int, route: Points2D, debug: dict[str, Debug]
    ) -> PackPlan | None:
        """Algorithm 3 as the paper: the leader hops (``HOP_FRACTIONS``), the DFS chains the rest."""
        self.motion = "chain"
        for fraction in HOP_FRACTIONS:
            round_.reset()
            hop, hop_path = point_along(route, self.step_radius * fraction)
            round_.assign(leader, hop, hop_path)
            plan = self.placement.tree_plan(round_, leader, "frontier", **debug)
            if plan is not None:
                return plan
        return None


def _robots_only(plan: PackPlan, vertices: Points2D, count: int) -> PackPlan:
    """``plan`` over robots and external nodes as a plan of the ``count`` robots, its links
    to the nodes moved to ``external_edges``; asserts that no node moved."""
    if np.any(plan.targets[count:] != vertices[count:]):
        raise AssertionError(f"an external node moved to {plan.targets[count:].tolist()}")
    inside = np.all(plan.tree_edges < count, axis=1)
    robots = plan.candidate_robot < count
    return replace(
        plan,
        targets=plan.targets[:count].copy(),
        paths=list(plan.paths[:count]),
        tree_edges=plan.tree_edges[inside].copy(),
        start_robot=plan.start_robot if plan.start_robot is not None and plan.start_robot < count else None,
        candidates=plan.candidates[robots],
        candidate_visibility=plan.candidate_visibility[robots],
        candidate_metric=plan.candidate_metric[robots],
        candidate_robot=plan.candidate_robot[robots],
        candidate_admissible=plan.candidate_admissible[robots],
        external_edges=plan.tree_edges[~inside].copy(),
    )
