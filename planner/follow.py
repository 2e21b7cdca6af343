"""Algorithm 3's moves (section II-E): the pack follows its leader to the frontier goal.

``PackPlanner`` (``planner/pack.py``) decides *when* the pack is in frontier mode and which
goal and leader it follows (``planner/goal.py``); ``FrontierFollower.plan`` is one iteration of
the following itself.

* **The paper's chain.** Decision: the pack does not jump to the goal in one plan. Each
  iteration the leader steps ``step_radius`` along its shortest path to the goal and the
  same DFS as Algorithms 1-2 (``Placement.tree_plan``), rooted at the leader, chains the
  others behind it within R_c * (1 - margin); with V ~ 0 everywhere the metric gain ties
  and the tie-break (shortest d) makes each robot trail its parent. So a long journey is a
  sequence of connected configurations of about one hop each, and ``leader_path`` carries
  the whole route for the recorder. A hop the others cannot follow is shortened
  (``HOP_FRACTIONS``).
* **When even the shortest hop cannot be followed** (a corridor, a doorway), with
  ``follow = "convoy"`` the pack moves as a convoy along the leader's trail
  (``planner/convoy.py``; another head may string them all and then leads), gathers, merges
  its path groups (``planner/merge.py``, with issue #11's rules on and a convex comm model),
  or walks back out of a tether (``planner/tether.py``) before it draws in
  (``Placement.contract``). Once the chain has stopped getting the leader closer
  (``FrontierGoal.stall`` > 0) the convoy is tried first and the chain after it.
* **External nodes.** The convoy, gather, merge and retreat move every vertex, so with nodes
  the pack only chains or draws in. Under fixed nodes a chain walk that fell back to a node
  and moves nobody is no chain: that hold, every iteration, stalled a taut tether in
  base-centre for good (issue #11); a shorter hop is tried, then the draw-in.

``motion`` names the move of the last plan (chain, convoy, gather, merge, retreat, contract)
for ``PackPlanner.motion``. Every move is one the placement or the convoy checks link by link
(their modules argue safety); a plan that moves nobody is counted by the planner's stall rule
and goal review, which is how the pack gets out of frontier mode (``planner/pack.py``).
"""

from __future__ import annotations

from core.polyline import path_length, point_along
from core.types import Points2D
from planner.config import PlannerConfig
from planner.convoy import best_chain, convoy_move, gather_move, path_joined
from planner.dash import explored_reach
from planner.goal import FrontierGoal
from planner.interface import PackPlan
from planner.merge import merge_move
from planner.placement import HOP_FRACTIONS, Debug, Placement
from planner.repeats import MoveMemory
from planner.round import Round, still
from planner.sight import walk_back_when_held
from planner.tether import TETHER


class FrontierFollower:
    """Algorithm 3's moves toward ``goal``; holds no state between calls but the last ``motion``.

    Args:
        config: tuning (``follow``, ``refuse_futile``), as the planner holds it.
        placement: the planner's placement (ranges, comm model, DFS, draw-in).
        goal: the planner's frontier goal and its leader (this may hand the lead on).
        memory: the planner's move memory (the retreat, issue #11's rules).
    """

    def __init__(self, config: PlannerConfig, placement: Placement, goal: FrontierGoal, memory: MoveMemory) -> None:
        self.config = config
        self.placement = placement
        self.goal = goal
        self.memory = memory
        self.motion = "chain"
        """How the last plan moves the pack: chain, convoy, gather, merge, retreat or contract."""

    def plan(self, round_: Round) -> PackPlan:
        """The leader hops along its shortest path to the goal; the DFS chains the rest behind it.

        If the others cannot follow even the shortest hop: a convoy, a gather, a merge or a
        retreat, then the draw-in (module docstring).
        """
        goal, placement = self.goal, self.placement
        transit_range, step_radius = placement.transit_range, placement.step_radius
        min_separation, comm_model = placement.min_separation, placement.comm_model
        assert goal.point is not None
        leader = goal.leader
        distance, via = round_.distances.to(leader, goal.point)
        route = round_.distances.path(leader, goal.point, int(via[0]))
        debug = {"frontier_goal": goal.point.copy(), "leader_path": route}
        convoy = self.config.follow == "convoy" and not round_.node_count
        # the paper's chain while it gets the leader closer; the convoy first once it does not
        convoy_first = convoy and goal.stall > 0
        if convoy and self.config.dash:  # over explored ground: one convoy move to where there is something to see
            plan = self._dash_plan(round_, leader, debug)
            if plan is not None:
                return plan
        if not convoy_first:
            plan = self._chain_plan(round_, leader, route, debug)
            if plan is not None:
                return plan
        if convoy:
            # path gaps up to the transit range: a link is never longer than its gap (convoy.py)
            chain = best_chain(round_.positions, round_.distances, leader, goal.point, transit_range)
            move = convoy_move(chain, step_radius, min_separation, round_.positions, comm_model)
            if move is not None and chain.order[0] != leader:  # another head strings them all
                goal.leader = leader = chain.order[0]
                goal.best, goal.stall = path_length(chain.trails[0]), 0
                debug["leader_path"] = chain.trails[0]
            self.motion = "convoy"
            if move is None:
                move = self.memory.holding(
                    gather_move(round_.positions, round_.distances, leader, transit_range, min_separation)
                )
                self.motion = "gather"
            # linked by radio, split by paths: one group walks to another (not under a wall-aware model: sight.py)
            if move is None and self.memory.issue11 and comm_model.convex:
                move = merge_move(round_.positions, round_.distances, transit_range, step_radius,
                                  min_separation, comm_model)  # fmt: skip
                self.motion = "merge"
            if move is not None:
                return placement.package_move(round_, leader, move, debug)
            if not self.config.refuse_futile:
                # No chain and no gather. If a robot is linked through a wall it cannot walk round
                # (no path within TETHER times the transit range), walk the last moves back.
                joined = path_joined(round_.positions, round_.distances, TETHER * transit_range)
                move = None if joined else self.memory.retreat(round_)
                if move is not None:
                    self.motion = "retreat"
                    return placement.package_move(round_, leader, move, debug)
        if convoy_first:
            plan = self._chain_plan(round_, leader, route, debug)
            if plan is not None:
                return plan
        if not self.config.refuse_futile:
            plan = placement.contract(round_, leader, "frontier", **debug)
            move = walk_back_when_held(self.memory, round_, plan)  # rule 2 of planner/sight.py
            if move is not None:
                self.motion = "retreat"
                return placement.package_move(round_, leader, move, debug)
            return plan
        # refuse_futile: nothing moves the pack forward. If a robot is linked through a wall it cannot walk
        # round (no path within TETHER times the transit range), walk the last moves back;
        # otherwise draw in, and walk back only if that moves nobody either. Only now: a
        # retreat from where the chain can still hop would be undone by that hop on the next
        # iteration (a two-iteration cycle that wedged the office of issue #11). A retreat
        # that leads back to a place the pack already moved on from is refused as a repeat
        # (``MoveMemory.repeats``), so walking back and forth cannot cycle either.
        joined = not convoy or path_joined(round_.positions, round_.distances, TETHER * transit_range)
        if not joined and (move := self.memory.retreat(round_)) is not None:
            self.motion = "retreat"
            return placement.package_move(round_, leader, move, debug)
        plan = placement.contract(round_, leader, "frontier", **debug)
        if convoy and joined and still(plan, round_.positions) and (move := self.memory.retreat(round_)) is not None:
            self.motion = "retreat"
            return placement.package_move(round_, leader, move, debug)
        self.motion = "contract"
        return plan

    def _dash_plan(self, round_: Round, leader: int, debug: dict[str, Debug]) -> PackPlan | None:
        """The dash (``planner/dash.py``): a convoy move longer than one hop, to the goal (``dash_to =
        "goal"``) or to where a robot's path first reaches ``gain_threshold`` of V (``"gain"``); None when
        that is within one hop or no chain holds."""
        goal, placement = self.goal, self.placement
        assert goal.point is not None
        chain = best_chain(round_.positions, round_.distances, leader, goal.point, placement.transit_range)
        if chain.left_out:
            return None
        move = None
        if self.config.dash_to == "goal":  # the whole trip in one move (``planner/dash.py``, "How far")
            route = path_length(chain.trails[0])
            if route > placement.step_radius:
                move = convoy_move(chain, route, placement.min_separation, round_.positions, placement.comm_model)
            if move is not None and move.step < route - 1e-9:
                move = None  # a shortened trip saves no iteration: stop where a path first sees V, as "gain"
        if move is None:
            reach = explored_reach(chain, round_.gain, self.config.gain_threshold)
            if reach <= placement.step_radius:
                return None
            move = convoy_move(chain, reach, placement.min_separation, round_.positions, placement.comm_model)
        if move is None or move.step <= placement.step_radius:
            return None
        if chain.order[0] != leader:  # another head strings them all, as for the convoy
            goal.leader = leader = chain.order[0]
            goal.best, goal.stall = path_length(chain.trails[0]), 0
            debug["leader_path"] = chain.trails[0]
        self.motion = "dash"
        return placement.package_move(round_, leader, move, debug)

    def _chain_plan(
        self, round_: Round, leader: int, route: Points2D, debug: dict[str, Debug]
    ) -> PackPlan | None:
        """Algorithm 3 as the paper: the leader hops (``HOP_FRACTIONS``), the DFS chains the rest."""
        self.motion = "chain"
        for fraction in HOP_FRACTIONS:
            round_.reset()
            hop, hop_path = point_along(route, self.placement.step_radius * fraction)
            round_.assign(leader, hop, hop_path)
            plan = self.placement.tree_plan(round_, leader, "frontier", **debug)
            # under fixed nodes, a walk that fell back to a node and holds everyone is no chain: that
            # hold, every iteration, stalled base-centre (module docstring); a shorter hop, then draw in
            fixed = round_.node_count and round_.node_targets is None
            if plan is not None and not (fixed and still(plan, round_.positions)):
                return plan
        return None
