"""The liveness fallback of the pack planner (issue #11): rewind to a convoy, then convoy on.

The paper's loop and its convoy (``planner/pack.py``) explore, but they can wedge: a hop and
the retreat that undoes it for ever, robots linked by radio through a wall with no short path
between them (*tethered*), creeping moves that see a cell now and then. ``Rewind`` is what the
pack does when the known cells have not grown by ``growth`` (``gain_threshold`` of a sensor
disc) over ``K = rewind_after`` iterations while a frontier goal is reachable by a robot's
footprint on the known map, or earlier, when the loop is *cycling*: the pack has come back
``stall_iterations // 2 + 1`` times, on a map that has not grown by ``growth`` since, to where a recorded move of two
or more moves before started (a hop and the retreat that undoes it; ``planner/cycles.py``, once per
growth of the map), or *holding*: ``stall_iterations + 1`` of the loop's plans in a row moved no robot
on such a map (``cycles.HoldRule``, once per growth of the map too). It has two phases.

1. **Rewind.** The pack is *sound* when a convoy can form: a chain (``convoy.build_chain``)
   strings every robot behind a head that has a route to the goal, consecutive robots joined
   by known paths of at most the transit range. While it is not, the latest recorded move is
   walked back exactly (``convoy.retreat_move``: the same paths reversed, each link checked
   at every synchronous sample). The moves walked back are every move since the last sound
   configuration the fallback stood in (or since the start), loop-erased: when the pack stands
   where a recorded move started, that move and the ones after it form a loop (a hop and the
   retreat that undid it, a move the trajectory stage held at its start) and are dropped. So
   the rewind never gives up early, never walks a cycle, and ends at the first sound
   configuration on the way back. A step cut short stays on the stack and is walked on.
   A step in one piece walks on over the moves below it, as far as the first start from which a
   chain forms, in one step checked on a spanning tree of its own (``walkback.joined_back``).
   A step that cannot be walked back in one piece (the reversed paths cross an obstacle seen
   since, closer than the execution guard allows: ``walkback.guard_clear``; the synchronous
   schedule is refused and the trajectory stage did not carry out its own timing either) is
   walked back *robot by robot* (``planner/walkback.py``): each robot
   alone, or the whole pack at once, along its shortest known path to where the move started,
   as far as every link and the spacing allow; when no such step leads there, toward where one of
   the ``SKIP`` moves before it started (the moves above are dropped).
2. **Convoy.** The head walks its shortest known route to the nearest reachable frontier
   goal and every other robot the same arc length along its trail (``convoy.convoy_move``),
   the chain's order kept from one iteration to the next (``planner/rewind_goals.py``: the
   goals and the chain), until the goal stops being
   frontier (explored: the fallback ends, the planner's own loop takes over again). A goal the
   convoy reaches, or cannot step toward, while it is still frontier is *tried* and the next
   nearest is taken; the tried goals are forgotten when the known cells grow. A sound pack
   whose convoy has no spaced step (two robots closer along the trail than the spacing, so every
   step would close them in) toward a goal it has not yet stepped toward walks the latest recorded
   move back first (phase 1), while there is one: soak 5 draw 278 (dense 8531, N 4) stood so with
   a pair 5.1 apart round a bend, tried every goal, and the loop's gather and unstick moved a third
   robot in and out from iteration 24 to 300. Not when that move is the fallback's own convoy step
   (``_Move.own``): walking it back returned the pack to where the next goal's convoy again made one
   step and no more, a step out and a step back per frontier goal (an office map_saver map at
   scale 0.75, N 8: coverage flat for 90 iterations); the goals are tried from where it stands.
   Once a convoy step toward the goal is made the record is cleared as before, so the fallback
   never walks its own convoy back and then repeats it.

**Safety.** Every move keeps every link: a convoy link is at most its arc gap along one
trail at every instant (``convoy.py``), and a rewind step is checked sample by sample on the
synchronous schedule before it is handed over; a step that schedule refuses (the forward move
was timed by the trajectory stage, not synchronously) is handed over for the stage to time, since
the forward timing run backwards is a connected one, and the stage carries out only timings it
has checked. No step stretches a tree link past the transit range, not even back to a length it
had where the move started (``walkback.stretched``: the stage admitted that only because the
forward move did not stretch it); such a step goes robot by robot, checked on its synchronous
samples too, on a tree that holds over the whole step (``walkback.step_tree``). Every path is
a piece of a roadmap path or of a path already driven (reversed only while it misses the known obstacles
inflated by the roadmap's margin, or by the guard's, ``walkback.guard_clear``: the guard halts nothing else).
A step in one piece may end at a start where a pair stood under the spacing (tracking error;
``retreat_move`` held that pair at every sample to min(spacing, its gap now, its gap there)). The
stage, measuring the spacing from now, refused it at once and the pack idled (a map_saver office,
N 6, R_c 25: 250 flat iterations); the plan carries that start's least gap (``PackPlan.min_separation``)
and the stage keeps it, never below two radii (``sim/guard.move_min_separation``): the physics let
the pack stand there. With ``exact_spacing`` such a step is refused.

**Liveness (argued on the known map, with the moves carried out as planned).** Take the
potential (map, tried goals, -remaining) lexicographically: the map is its known cells, then its
occupied ones (a hit may turn a FREE cell OCCUPIED; neither goes back); *remaining* is, in the
rewind, the stack of moves to walk back and then the robots' path distances to where the step
heads, summed, and the head's route length in the convoy. While the map does not change: a
rewind step in one piece pops one move or more (the stack is finite); a step robot by robot drops moves
or walks the robots ``MIN_STEP`` closer to where the top move started (``walkback.py``); a
timed step the stage did not carry out is not tried again for that move; a convoy step
from a sound configuration leaves it sound (each robot stays at its arc gap behind the one
ahead on the same trail, so the kept order still chains; a robot that ends a hair off its trail,
in the strip along an edge where no graph vertex is tangent, is connected by ``Roadmap.escape``)
and shortens the head's route by at least ``MIN_STEP``, so it never returns to the rewind (an
unspaced convoy walks back only before the goal's first convoy step, popping the record as any
rewind step does); a goal reached or refused is tried, and the goals on an unchanged map are finite. So within
finitely many iterations the map grows (which may change paths, and the argument starts again on the grown map) or every
reachable goal is tried, and the fallback hands back to the planner's loop, whose own rules
end the run (``goal.py``: a blacklist that holds every reachable goal ends it honestly).
The map is finite, so the run ends at its target or with "no reachable frontier".

**What it does not cover, said plainly.** Moves the trajectory stage does not carry out: after
``IDLE`` fallback moves in a row that left the pack where it stood, it hands back to the loop.
A rewind step that no robot can walk even a quarter of alone, toward any of the ``SKIP + 1``
latest starts (the record is then cleared), or a stack walked back to its bottom without
a sound configuration (a bottom that was sound on the map of then may be tethered on the map
of now): the fallback then gathers (``convoy.gather_move``) if it can and otherwise hands
back to the planner's loop. A gather is not recorded (a rewind would walk it back, and the two
would alternate): each one shortens the pack's shortest-path tree, so the gathers end. The
fallback is off while the pack has external nodes (a base): its moves move every vertex.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
from scipy.spatial.distance import pdist

from core.polyline import path_length
from core.types import Point2D, Points2D
from planner.config import PlannerConfig
from planner.convoy import MIN_STEP, ConvoyMove, convoy_move, gather_move, retreat_move
from planner.cycles import CycleRule, HoldRule
from planner.interface import PackPlan
from planner.journey import Journeys
from planner.placement import Placement
from planner.rewind_goals import convoy_chain, explored, nearest_goal, reachable
from planner.round import Round, separated, still
from planner.spec import PackSpec
from planner.walkback import (
    chain_forms,
    guard_clear,
    joined_back,
    misses_obstacles,
    shortest_ways,
    split_back,
    stretched,
)

GOALS_PER_CALL = 4
"""How many frontier goals one call tries (nearest first) before it hands back [goals]."""

HISTORY = 1000
"""The most moves kept to walk back (more than any run's iterations) [moves]."""

AT = 0.5
"""The pack stands where a recorded move started when every robot is this close to its start
(about the tracking error of a robot that halted) [map units]."""

IDLE = 3
"""After this many fallback moves in a row that the pack did not carry out (the trajectory stage
held it), the fallback hands back to the planner's loop [calls]."""

SKIP = 4
"""How many recorded moves below the latest one a walk back robot by robot may head for [moves]."""


@dataclass(frozen=True)
class _Move:
    """A recorded move: where the robots stood, each one's path, and the tree it kept."""

    start: Points2D
    paths: list[Points2D]
    edges: npt.NDArray[np.int64]
    known: int = -1
    """The known cells when the move was planned (-1: not recorded)."""
    own: bool = False
    """A convoy step of the fallback itself (not walked back for an unspaced convoy)."""


class Rewind:
    """The fallback's state between planning calls (module docstring).

    Args:
        config: tuning (``rewind_after``: K, 0 = off; ``gain_threshold``: the growth that counts).
        spec: the pack's sensing range.
        placement: the planner's placement (ranges, comm model, packaging of a move).

    Attributes:
        phase: None (the planner's loop plans), ``"rewind"`` or ``"convoy"``.
        motion: how the last fallback plan moved the pack (rewind, convoy, gather).
    """

    def __init__(self, config: PlannerConfig, spec: PackSpec, placement: Placement) -> None:
        self.after = config.rewind_after
        self.growth = config.gain_threshold * np.pi * spec.sensing_range**2
        self.spec = spec
        self.config = config
        self.placement = placement
        self.phase: str | None = None
        self.motion = "rewind"
        self.reason = ""
        """Why the fallback last handed back to the planner's loop (for the trace and the log)."""
        self._moves: list[_Move] = []
        self._known: list[int] = []  # known cells at the latest calls, oldest first
        self._tried: list[Point2D] = []
        self._tried_at = -1  # known cells when the tried goals were last forgotten
        self._goal: Point2D | None = None
        self._order: list[int] | None = None  # the convoy's chain, head first
        self._popped = False
        self._convoyed = False  # the last fallback plan is a convoy step (``remember`` marks its move own)
        self._last: Points2D | None = None  # where the pack stood at the last fallback plan
        self._idle = 0  # fallback plans in a row after which the pack stood where it stood
        self.timed = False
        """Whether the last rewind step is one the synchronous check refused (``_timed_back``)."""
        self.left = -np.inf
        """Before the last rewind step, if it went robot by robot (``_split_back``): the robots' path
        distances to where they head, summed (else -inf: the step ends where its move started)."""
        self._timed_targets: Points2D | None = None  # where the last timed rewind step was to end
        self._timed_move: _Move | None = None  # the move it walked back
        self._untimed: _Move | None = None  # a move whose timed walk back the stage did not carry out
        self.cycles = CycleRule(self.growth, config.stall_iterations)  # the fallback also starts when the loop cycles
        self.holds = HoldRule(self.growth, config.stall_iterations)  # or holds the pack (``planner/cycles.py``)
        self.journeys = Journeys(placement.step_radius)  # a journey that gets closer is no stall (journey.py)

    @property
    def enabled(self) -> bool:
        return self.after > 0

    def plan(self, round_: Round, goal: Point2D | None = None) -> PackPlan | None:
        """The fallback's plan for this call, or None when the planner's loop plans; ``goal`` is
        the loop's frontier goal (with ``spare_journeys``, ``planner/journey.py``)."""
        if not self.enabled or round_.node_count:
            return None
        if self._timed_targets is not None and np.abs(self._timed_targets - round_.positions).max() > AT:
            self._untimed = self._timed_move  # the stage found no timing: walk it back robot by robot
        self._timed_targets = self._timed_move = None
        known = int(np.count_nonzero(round_.belief.known))
        self._erase_loops(round_.positions, known)
        self._known = [*self._known[-self.after :], known]
        if self.config.spare_journeys and self.journeys.progressed(round_, goal if self.phase is None else None, known):
            self._known = [known]  # the loop's journey got nearer than ever: no stall (journey.py)
        if known != self._tried_at:
            self._tried, self._tried_at = [], known
        if self.phase is not None and self._last is not None and np.abs(self._last - round_.positions).max() <= AT:
            self._idle += 1  # the trajectory stage did not carry the last fallback move out
        else:
            self._idle = 0
        if self._idle >= IDLE:
            self.reason = f"{IDLE} fallback moves in a row not carried out"
            self.stop()
        if self.phase is None:
            window = self._known
            flat = len(window) > self.after and window[-1] - window[0] < self.growth
            if not flat and not self.cycles.cycling(known) and not self.holds.holding(known):
                return None
            self.phase = "rewind"
        plan = self._fallback(round_)
        if plan is None:
            self.stop()
        self._last = None if plan is None else np.array(round_.positions, copy=True)
        return plan

    def stop(self) -> None:
        """Hand back to the planner's loop; the flat window starts afresh."""
        self.phase, self._goal, self._order = None, None, None
        self._known, self._last, self._idle = self._known[-1:], None, 0

    def remember(self, start: Points2D, plan: PackPlan, node_count: int = 0) -> None:
        """Record the move ``plan`` makes from ``start`` (a rewind step is not: it walks one back)."""
        if not self.enabled or node_count:
            return
        own, self._convoyed = self._convoyed, False
        if self._popped:
            self._popped = False
            return
        if plan.termination is None and not still(plan, start):
            known = self._known[-1] if self._known else -1
            move = _Move(np.array(start, copy=True), list(plan.paths), plan.tree_edges, known, own)
            self._moves = [*self._moves[-HISTORY + 1 :], move]

    def _erase_loops(self, positions: Points2D, known: int) -> None:
        """Drop the recorded moves since the pack last stood where it stands now: they form a loop
        (a move cut short at its start by a halt, a hop and the retreat that undid it), and the moves
        before it still lead here from the bottom of the stack. Each loop is told to ``cycles``."""
        for index in range(len(self._moves) - 1, -1, -1):
            if np.abs(self._moves[index].start - positions).max() <= AT:
                self.cycles.returned(self._moves[index].known, len(self._moves) - index, known)
                del self._moves[index:]
                return

    # ---- the two phases ----

    def _fallback(self, round_: Round) -> PackPlan | None:
        for _ in range(GOALS_PER_CALL):
            if self._goal is not None and explored(round_, self._goal):
                self.reason = "goal explored"
                return None  # done: the planner's loop takes over again
            if self._goal is None or not reachable(round_, self._goal):
                sensing, cells = self.spec.sensing_range, self.config.min_frontier_cells
                self._goal, self._order = nearest_goal(round_, sensing, cells, self._tried), None
                if self._goal is None:
                    self.reason = "no untried reachable goal"
                    return None  # every reachable goal tried: the loop's own rules end the run
            chain = convoy_chain(round_, self._goal, self._order, self.placement.transit_range)
            if chain is None:
                self.phase = "rewind"
                return self._rewind(round_)
            move = convoy_move(chain, self.placement.step_radius, self.placement.min_separation, round_.positions)
            unspaced = move is None and self._order is None and self._moves and not self._moves[-1].own
            if unspaced and path_length(chain.trails[0]) >= MIN_STEP:
                # sound, but no convoy step is spaced: walk a recorded move back, before the first
                # convoy step toward this goal only (module docstring, 2.; soak 5 draw 278)
                self.phase = "rewind"
                return self._rewind(round_)
            self.phase = "convoy"
            if self._order is None:
                self._moves.clear()  # sound here: no rewind need walk back further
            self._order = chain.order
            if move is not None:
                self.motion, self._convoyed = "convoy", True
                return self._package(round_, chain.order[0], move, chain.trails[0])
            self._tried.append(self._goal)  # reached, or no step is spaced: try the next goal
            self._goal, self._order = None, None
        self.reason = f"{GOALS_PER_CALL} goals tried"
        return None

    def _rewind(self, round_: Round) -> PackPlan | None:
        """Walk the latest recorded move back, or gather when there is none to walk back."""
        placement = self.placement
        while self._moves:
            # the move stays on the stack until the pack stands where it started (``_erase_loops``
            # pops it then): a step the trajectory stage cut short is walked back on the next call
            last = self._moves[-1]
            if all(path_length(p) < MIN_STEP for p in last.paths):
                self._moves.pop()
                continue  # a creep: nothing to walk back
            # exact_spacing: no gap restored below a pair's gap now (module docstring, Safety)
            move = retreat_move(
                round_.positions, last.start, last.paths, placement.transit_range, placement.comm_model,
                placement.min_separation, last.edges, restore_gaps=not self.config.exact_spacing,
            )  # fmt: skip
            if (
                move is not None
                and not misses_obstacles(round_.roadmap, move.paths)
                and not guard_clear(round_.belief, move.paths, self.spec.robot_radius)
            ):
                move = None  # the way back crosses an obstacle seen since: the stage would halt on it
            if move is not None and self._goal is not None:  # on to the first start a convoy forms from
                move = self._joined(round_, move, self._goal)
            self.timed, self.left = False, -np.inf
            if move is None and self._untimed is not last and misses_obstacles(round_.roadmap, last.paths):
                move = self._timed_back(round_, last)  # left to the trajectory stage to time
                self.timed = move is not None
                self._timed_targets, self._timed_move = (None, None) if move is None else (move.targets, last)
            restored = move is not None  # in one piece: it ends at a recorded start
            if move is None:  # robot by robot, each step checked (``walkback.py``)
                move = self._split_back(round_)
            if move is None:
                self._moves.clear()
                self.reason = "a rewind step refused"
                break
            self.motion, self._popped = "rewind", True
            plan = self._package(round_, 0, move, None)
            closest = float(pdist(move.targets).min()) if restored and len(move.targets) > 1 else np.inf
            # a start where a pair stood closer than the spacing: the stage keeps that gap (Safety)
            return replace(plan, min_separation=closest) if closest < placement.min_separation else plan
        else:
            self.reason = "nothing left to walk back"
        move = gather_move(round_.positions, round_.distances, 0, placement.transit_range, placement.min_separation)
        if move is None:
            return None
        # not recorded: walking a gather back undoes the step toward soundness it made, and the two
        # alternated for ever (issue #11, dense 8476); unrecorded, repeated gathers shorten the tree
        self.motion, self._popped = "gather", True
        return self._package(round_, 0, move, None)

    def _joined(self, round_: Round, move: ConvoyMove, goal: Point2D) -> ConvoyMove:
        """``move`` and the recorded moves below it walked back in one checked step, up to the first
        start from which a chain to ``goal`` forms (``walkback.joined_back``): the rewind walks on
        from every start where none does, one recorded move per call (office 1876: 26 calls)."""
        placement, transit = self.placement, self.placement.transit_range
        older = ((m.start, m.paths, m.edges) for m in reversed(self._moves[:-1]))
        sound = lambda positions: chain_forms(round_.roadmap, positions, goal, transit)  # noqa: E731
        clear = lambda paths: (misses_obstacles(round_.roadmap, paths)  # noqa: E731
                               or guard_clear(round_.belief, paths, self.spec.robot_radius))  # fmt: skip
        return joined_back(move, older, transit, placement.min_separation, placement.comm_model, sound, clear)[0]

    def _timed_back(self, round_: Round, last: _Move) -> ConvoyMove | None:
        """The recorded move walked back with its timing left to the trajectory stage, when the
        synchronous schedule of the reversed paths is refused: the move was carried out under the
        stage's timing, and that timing run backwards keeps every link of it, so a connected timing
        of the reversed paths exists; the stage checks whatever timing it carries out. None when the
        targets are closer than the spacing allows (``round.separated``), or when a link of the tree
        ends longer than the transit range and than it is now (``stretched``)."""
        placement = self.placement
        move = retreat_move(round_.positions, last.start, last.paths, np.inf, placement.comm_model, 0.0, last.edges)
        if move is None or not separated(move.targets, round_.positions, placement.min_separation):
            return None
        if stretched(round_.positions, move.targets, move.edges, placement.transit_range):
            return None
        return move

    def _split_back(self, round_: Round) -> ConvoyMove | None:
        """Walk back toward where the latest recorded move started, robot by robot, each step
        checked (``walkback.split_back``), each robot along its shortest known path there (the
        recorded path may cross an obstacle seen since, and the stage halts a robot about to run
        into one). When no step leads there, the start of one of the ``SKIP`` moves before it is
        tried (each is a configuration the pack stood in, joined to the bottom of the stack by
        the moves below it), and the moves above the one taken are dropped."""
        placement = self.placement
        for index in range(len(self._moves) - 1, max(len(self._moves) - 1 - SKIP, -1), -1):
            start = self._moves[index].start
            walks, left = shortest_ways(round_.distances, round_.positions, start)
            move = split_back(
                round_.positions, walks, placement.transit_range, placement.min_separation, placement.comm_model
            )
            if move is not None:
                del self._moves[index + 1 :]
                self.left = left
                return move
        return None

    def _package(self, round_: Round, leader: int, move: ConvoyMove, route: Points2D | None) -> PackPlan:
        debug = {"frontier_goal": np.array(self._goal)} if self._goal is not None else {}
        if route is not None:
            debug["leader_path"] = route
        return self.placement.package_move(round_, leader, move, debug)
