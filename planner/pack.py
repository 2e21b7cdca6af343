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
  with the largest metric gain over all robots, not a fixed "robot 1". The pack follows
  its leader there one hop per iteration, the others chained behind it by the same DFS;
  when even the shortest hop cannot be followed (a corridor, a doorway) it moves as a
  convoy, gathers, merges its path groups or walks back out of a tether before it draws in
  (``planner/follow.py``).
* **Done**: no frontier goal is reachable at all (``"no reachable frontier"``), or every
  reachable one failed again after the blacklist was cleared on a map that has not changed
  since (``"every reachable frontier failed"``); the plan holds every robot.

Modes do not flap: a frontier goal is kept until it is explored, reached or failed; after
an explored one the DFS resumes only when its best candidate sees ``resume_gain``, and after
a failed one the next goal is chosen at once. K = ``stall_iterations``: an iteration whose
known cells did not grow is stalled, and K in a row hand the DFS over to Algorithm 3.

**Liveness fallback (issue #11, ``rewind_after``).** When the known cells stop growing for K
iterations the pack walks its moves back until a convoy can form and convoys to the nearest
frontier (``planner/rewind.py`` argues why this ends). Opt-in: no futile plan, no repeated
move (``refuse_futile``, ``refuse_repeats``, ``planner/repeats.py``).

A frontier goal is dropped when its neighbourhood stops being frontier (explored on
the way), and counted as a failed attempt when the leader reaches it and the
frontier is still there, when it becomes unreachable, or when the leader's remaining
distance has not shrunk for ``stall_iterations`` iterations. ``blacklist_after``
failures blacklist it. Each of those paths ends in another goal or in "done", so a
pack that stops making progress changes mode instead of looping.

The placement itself (admissible candidates, trackable motions, the fallbacks of a
robot with no candidate, holding) is ``planner/placement.py``; the frontier goal's
choice and review are ``planner/goal.py``; Algorithm 3's moves toward it are ``planner/follow.py``.

**Wall-aware models (issue 15).** Under line of sight or path loss every move is checked
under ``core.comm.KnownSightModel`` on the belief, and five rules keep such a pack from
standing still for good; ``planner/sight.py`` argues safety and liveness.

**External nodes** (``plan(..., external_nodes)``: a base station, ``core/nodes.py``)
join the round as vertices after the robots whose targets are where they stand
(``planner/placement.py`` says how the DFS treats them). They are never Algorithm 3's
leader, and the convoy, gather and retreat moves (which move every vertex) are not used
while there are any: the pack follows its leader by the paper's chain, else draws in toward
the first node (under fixed nodes a walk from the node that moves nobody is no chain:
``planner/follow.py``). The plan handed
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

import numpy as np

from core.comm import CommModel
from core.nodes import ExternalNode, node_positions
from core.types import Points2D
from planner.belief import BeliefMap
from planner.config import PlannerConfig
from planner.follow import FrontierFollower
from planner.frontier import Blacklist
from planner.gain import GainMemory, VisibilityGain
from planner.goal import FrontierGoal
from planner.honest import bevel_reaches
from planner.interface import FRONTIER_FAILED, NO_REACHABLE_FRONTIER, PackPlan, planned_node_positions, robots_only
from planner.paths import Roadmap, RoadmapCache
from planner.placement import Placement
from planner.reconnect import reconnect_plan
from planner.repeats import MoveMemory
from planner.rewind import Rewind
from planner.round import Round, separated, still
from planner.sight import wall_aware_config
from planner.spec import PackSpec
from planner.sweep import sweep_plan
from planner.unstick import creeping, unstick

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
        config = wall_aware_config(config, spec)  # rule 3 of planner/sight.py
        self.config = config
        self.spec = spec
        self.placement = Placement(config, spec)
        self.goal = FrontierGoal(config, spec)
        self._stall = 0
        self._last_known: int | None = None
        self.memory = MoveMemory(config, spec, self.placement)
        self.rewind = Rewind(config, spec, self.placement)
        self.follow = FrontierFollower(config, self.placement, self.goal, self.memory)  # Algorithm 3's moves
        self.motion = "dfs"
        """How the last plan moves the pack: dfs, convoy, gather, retreat or chain (the paper's Algorithm 3)."""
        self._travelling = False  # in Algorithm 3 since the DFS last found enough gain
        self._gain_memory = GainMemory()  # V of sensor windows, reused while they do not change
        self._roadmaps = RoadmapCache(
            self.placement.ranges.inflation, spec.robot_radius, config.simplify_tolerance, config.outline == "traced"
        )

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
        moving = any(not node.fixed for node in external_nodes)
        round_ = self._round(belief, current if moving else vertices, nodes, moving)
        reconnect = reconnect_plan(self.placement, round_, current)
        if reconnect is not None and not still(reconnect, vertices):  # a held reconnect explores instead
            self.motion = "reconnect"
            return robots_only(reconnect, vertices, len(positions)) if len(nodes) else reconnect
        # issue #11's liveness fallback, when the loop has stalled
        plan = rewound = self.rewind.plan(round_, self.goal.point)
        if plan is not None:  # the loop chooses a goal afresh after it; its retreat does not walk back a rewind
            self.motion, self.goal.point = self.rewind.motion, None
            self.memory.retreated = self.rewind.motion == "rewind"
        else:
            modes = self._stall, self._travelling
            plan = self._loop_plan(round_, vertices)
            if plan.termination == NO_REACHABLE_FRONTIER and self._bevel_reaches(belief, positions):
                # the claim was false: this call plans again, from the same mode, on the bevel (planner/honest.py)
                self._roadmaps.bevel()
                self._stall, self._travelling = modes
                round_ = self._round(belief, current if moving else vertices, nodes, moving)
                plan = self._loop_plan(round_, vertices)
        # the loop's holds in a row (a fallback plan breaks the run): ``planner/cycles.HoldRule``; with
        # refuse_futile a hold already fails the goal at once (``_futile``), the loop's own way out
        held = rewound is None and not self.config.refuse_futile and plan.termination is None and still(plan, vertices)
        self.rewind.holds.planned(held, int(np.count_nonzero(belief.known)))
        self.rewind.remember(positions, plan, len(nodes))
        self.memory.remember(vertices, positions, plan, len(nodes))
        return robots_only(plan, vertices, len(positions)) if len(nodes) else plan

    def _round(self, belief: BeliefMap, sources: Points2D, nodes: Points2D, moving: bool) -> Round:
        """This call's round on the roadmap of ``belief``, distances from ``sources``."""
        roadmap = self.roadmap(belief)
        return Round(
            belief,
            sources,
            roadmap,
            VisibilityGain(belief, self.spec.sensing_range, self._gain_memory),
            roadmap.distances_from(sources),
            node_count=len(nodes),
            node_targets=nodes if moving else None,
            union_gain=self.config.union_gain and not len(nodes),  # not with nodes: ``scoring.spreads``
            swath_gain=self.config.swath_gain if self.config.union_gain and not len(nodes) else "off",
        )

    def _bevel_reaches(self, belief: BeliefMap, robots: Points2D) -> bool:
        """``verify_unreachable``: a frontier the mitred roadmap calls unreachable is reachable
        on the bevelled one (``planner/honest.py``)."""
        spec, config = self.spec, self.config
        if not config.verify_unreachable:
            return False
        return bevel_reaches(self._roadmaps, belief, robots, spec.sensing_range, config.min_frontier_cells)

    def _loop_plan(self, round_: Round, vertices: Points2D) -> PackPlan:
        """The planner's loop: one attempt, then the opt-in rules of ``planner/repeats.py``."""
        plan = self._plan_once(round_)
        if self.config.refuse_repeats and not self.config.refuse_futile:
            plan, motion = self.memory.unrepeated(round_, plan, lambda: self._replan(round_))
            self.motion = motion or self.motion
        for _ in range(REPLANS if self.config.refuse_futile else 0):
            if not self._futile(vertices, plan):
                break
            plan = self._replan(round_)
        else:
            if self.config.refuse_futile and self._futile(vertices, plan) and not still(plan, vertices):
                self.motion = "hold"
                plan = self.placement.hold(round_, 0, plan.mode, None)
        refuse = self.config.refuse_futile
        if refuse and plan.termination is None and not separated(plan.targets, vertices, self.min_separation):
            self.motion = "hold"  # never hand the trajectory stage targets it would refuse
            plan = self.placement.hold(round_, 0, plan.mode, None)
        return plan

    def _plan_once(self, round_: Round) -> PackPlan:
        """One attempt: Algorithms 1-3, then ``planner/unstick.py`` if nobody would move."""
        self.memory.retreated = False
        self.motion = "dfs"
        plan = self._plan(round_)
        if plan.termination is None and (
            still(plan, round_.settled) or self._creeps(plan, round_.settled[: len(plan.targets)])
        ):
            plan, moved = unstick(self.placement, round_, plan, self._skips_creeps)
            self.motion = "unstick" if moved else self.motion
            if self.rewind.enabled and not moved and self.goal.point is None and still(plan, round_.settled):
                # a DFS plan that moves nobody sees nothing new, so the next call sees the same map
                # from the same places: waiting out the K-stall rule only idles (issue #11, office
                # 1876: 5 idle iterations after each failed goal); Algorithm 3 takes over at once.
                # With issue #11's fallback only: pack-paper (rewind_after = 0) keeps the paper's K rule
                self._stall = self.config.stall_iterations
        return plan

    def _replan(self, round_: Round) -> PackPlan:
        """After a futile or repeated plan: escalate (``_escalate``), then one fresh attempt."""
        self._escalate()
        return self._plan_once(round_)

    @property
    def _skips_creeps(self) -> bool:
        """``skip_creeps`` (or ``refuse_repeats``): a creep counts as still (``planner/unstick.py``)."""
        return (self.config.skip_creeps or self.config.refuse_repeats) and not self.config.refuse_futile

    def _creeps(self, plan: PackPlan, positions: Points2D) -> bool:
        """With ``skip_creeps``: True when no robot of ``plan`` moves ``MIN_STEP`` (a creep that
        sees nothing new but, once in a while one cell, keeps the K rule from ever counting to K)."""
        return self._skips_creeps and creeping(plan, positions)

    def _futile(self, vertices: Points2D, plan: PackPlan) -> bool:
        """True when ``plan`` cannot help: a repeated move (``MoveMemory.repeats``), or no motion at all.

        A hold scans nothing new, so the next call would see the same map and positions and
        hold again: with a frontier goal the goal fails at once (not after K held iterations)
        and the next goal is tried; in DFS mode the stall rule hands over to Algorithm 3 at once.
        """
        if plan.termination is not None:
            return False
        if still(plan, vertices):
            return self.goal.point is not None or self._stall < self.config.stall_iterations
        return self.memory.repeats(vertices, plan)

    def _escalate(self) -> None:
        """The next plan must differ: the frontier goal counts one failure and is given up (the
        next attempt chooses another, or the same one until it is blacklisted, and the
        blacklist ends in "done"); in DFS mode the stall rule hands over to Algorithm 3."""
        if self.goal.point is not None:
            self.goal.fail()
        else:
            self._stall = self.config.stall_iterations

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
                if self.config.scrap_gain > 0 and not round_.node_count and self._scraps(round_, plan):
                    best_visibility = 0.0  # a hop on scraps: Algorithm 3 takes over (``_scraps``)
                # rate_switch: Algorithm 3 also when the best frontier earns more per unit of travel
                slow = self.config.rate_switch and self.goal.best_rate(round_) > best_visibility / self.step_radius
                if best_visibility >= enough and self._stall < self.config.stall_iterations and not slow:
                    self._travelling = False
                    swept = sweep_plan(self.placement, round_, plan) if self.config.sweep else None
                    self.motion = "sweep" if swept is not None else self.motion
                    return swept if swept is not None else plan
            self._travelling = True
            self._stall = 0
            round_.reset()
            if not self.goal.choose(round_, self._last_known):
                reason = FRONTIER_FAILED if self.goal.exhausted else NO_REACHABLE_FRONTIER
                return self.placement.hold(round_, 0, "done", reason)
        plan = self.follow.plan(round_)
        self.motion = self.follow.motion
        return plan

    def _scraps(self, round_: Round, plan: PackPlan) -> bool:
        """True when the DFS plan's moved robots together see less than ``scrap_gain`` of a sensor disc
        where they stop (sum of V over the targets that move; issue #11, soak 11's office 7564).

        Why: the paper hands over to Algorithm 3 on the *best* candidate's V alone (``gain_threshold``
        = 0.02, about 6 cells at R_s 10), so a small pack in the scraps of a searched room hops on and
        on, each hop an iteration that sees 16-90 cells (traced: 44-54 of 300 iterations in the three
        N 2 stalls, office 7564, dense 7308, maze 854, where a DFS hop into the open sees 630-940).
        Since the dash (``planner/dash.py``) the journey to a real frontier over explored ground costs
        one or two iterations, not one per hop. The sum over the moved robots (not the best V) keeps a
        large pack's DFS, whose robots each see a little, going: the stricter per-iteration rule that
        wedged 14 robots on paper-dense (``_count_stall``) judged the pack by its growth. Only the
        mode changes, never what is admissible: every move is still one of Algorithms 1-3's, checked
        as before. It ends: Algorithm 3's goals are explored, fail or are blacklisted as before.
        Not with external nodes (a base station, the fixed-base baseline): there the pack only
        chains (no convoy, so no dash), and the journey costs a hop per iteration again.
        """
        moved = np.any(plan.targets != round_.settled[: len(plan.targets)], axis=1)
        if not moved.any():
            return False  # a plan that moves nobody is handled by ``_plan_once`` (unstick, the stall rule)
        return float(round_.gain(plan.targets[moved]).sum()) < self.config.scrap_gain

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
        self.memory.map_grew(known, self._last_known, grew)
        self._last_known = known
