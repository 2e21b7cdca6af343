"""What the pack planner remembers of its own moves: the no-repeat rules and the retreat (issue #11).

``PackPlanner`` owns one ``MoveMemory``. It keeps the moves made since the known cells last
grew (``repeats`` compares a plan with them) and the moves that can be walked back out of a
tether (``retreat``, ``convoy.retreat_move``; with issue #11's fallback on, on over the older
moves to the first start where the pack is joined, in one checked step: ``walkback.joined_back``).

**No futile plan (opt-in: ``refuse_futile``).** Since the known cells last grew, the planner
never proposes a move it already made from the same place (``REPEAT``), nor a plan that moves
nobody: it escalates instead (``PackPlanner._escalate``: the frontier goal counts a failure and
another is chosen, or the DFS hands over to Algorithm 3 at once) and plans again, up to
``REPLANS`` times, then holds. *Why this is live:* with the map and the positions unchanged the
planner's inputs are the same, so a repeated move can only lead where it led before; a refused
plan (the trajectory stage halted, nobody moved) is the one-step case, and a move and the
retreat that undoes it the two-step one. Each escalation spends one failed attempt of a goal,
goals are finite and blacklisted after ``blacklist_after`` failures, and a blacklist that holds
every reachable goal ends the run honestly (``"every reachable frontier failed"``) unless the
map grows meanwhile, which clears the memory of moves. So a pack either learns something new
or ends, instead of cycling. What it does not prove: that a reachable frontier is always
*reached* (a goal may be given up when only a longer detour, which no move of this planner
proposes, would get the pack through).

**No repeated move (opt-in: ``refuse_repeats``).** The narrower rule: since the known cells
last grew by ``gain_threshold`` of a sensor disc, a move already made from the same place is
replaced by a walk further back, else by one escalation, else by a hold (``unrepeated`` argues
it); holds and the creeping plans that move nobody ``MIN_STEP`` are left to
``planner/unstick.py`` and the K rule. It is what ended the forward-move / retreat cycles of
the office soak draws without failing up to five goals an iteration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from core.polyline import path_length
from core.types import Points2D
from planner.config import PlannerConfig
from planner.convoy import MIN_STEP, ConvoyMove, path_joined, retreat_move
from planner.interface import PackPlan
from planner.motion import links_hold
from planner.placement import Placement
from planner.round import Round, still
from planner.spec import PackSpec
from planner.tether import TETHER
from planner.walkback import joined_back

HISTORY = 40
"""How many past moves the pack remembers to walk back out of a tether [iterations]."""

REPEAT = 1.0
"""Two moves are the same when every robot's start and target are this close [map units]
(a few times the tracking error of a robot that followed its trajectory)."""


class MoveMemory:
    """The moves since the known cells last grew, and the moves the pack can walk back.

    Args:
        config: tuning (``refuse_futile``, ``refuse_repeats``, ``gain_threshold``).
        spec: the pack's ranges (the sensor disc the ``refuse_repeats`` memory is measured in).
        placement: the planner's placement, whose ranges and comm model a retreat is judged by.
    """

    def __init__(self, config: PlannerConfig, spec: PackSpec, placement: Placement) -> None:
        self.config = config
        self.spec = spec
        self.placement = placement
        self.retreated = False
        """Whether the current attempt is a retreat (it is not put back on the history)."""
        self._known = 0  # known cells when the move memory was last cleared (refuse_repeats)
        self._history: list[tuple[Points2D, list[Points2D], npt.NDArray[np.int64]]] = []
        self._moves: list[tuple[Points2D, Points2D]] = []  # (starts, targets) since the known cells grew

    @property
    def issue11(self) -> bool:
        """Whether one of issue 11's opt-in rules is on (they add the merge move and skip tiny
        moves in the retreat; without them the planner is exactly the one before)."""
        return self.config.refuse_repeats or self.config.refuse_futile

    def map_grew(self, known: int, last_known: int | None, grew: bool) -> None:
        """Forget the moves made when the map has changed enough to lead them somewhere new."""
        if self.config.refuse_repeats and not self.config.refuse_futile:
            # the move memory outlives growth below what the DFS counts as gain (a few cells seen
            # past a corner as the pack creeps): such a map leads a repeated move where it led before
            disc = np.pi * self.spec.sensing_range**2
            if last_known is None or known - self._known >= self.config.gain_threshold * disc:
                self._moves.clear()
                self._known = known
        elif grew:
            self._moves.clear()  # a changed map may make an old move lead somewhere new

    def remember(self, vertices: Points2D, positions: Points2D, plan: PackPlan, node_count: int) -> None:
        """Record the move ``plan`` makes from ``vertices`` (robots then nodes; ``positions`` the robots)."""
        if self.issue11 and not still(plan, vertices):  # only these rules read the moves
            self._moves.append((vertices.copy(), plan.targets.copy()))
        if not node_count and not self.retreated and not still(plan, positions):  # a hold has nothing to undo
            self._history = [*self._history[-HISTORY + 1 :], (positions, list(plan.paths), plan.tree_edges)]

    def repeats(self, vertices: Points2D, plan: PackPlan) -> bool:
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

    def unrepeated(
        self, round_: Round, plan: PackPlan, replan: Callable[[], PackPlan]
    ) -> tuple[PackPlan, str | None]:
        """``plan``, or instead of a move already made from here (``repeats``) a walk further back,
        else one escalation and a fresh plan (``replan``), else a hold (the ``refuse_repeats`` rule).

        Returns the plan and how it moves the pack ("retreat", "hold"), None when that is the
        plan's own (``plan``, or the fresh one).

        **Liveness.** The forward moves and the retreats that undid them were the cycle that
        kept 19 of 28 office soak draws at the iteration limit: a chain hop (or an ``unstick``
        DFS) walks the pack into a tether, the retreat walks it back, the same hop follows, and
        the stall counter fails goal after goal without anything else happening. With the map
        unchanged a repeated move can only lead where it led before, so it is replaced:

        1. by the retreat (``retreat``): the moves that brought the pack here are popped one by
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
        if plan.termination is not None or not self.repeats(vertices, plan):
            return plan, None
        move = None if round_.node_count else self.retreat(round_)
        if move is not None:
            leader = plan.start_robot if plan.start_robot is not None else 0
            debug = {k: v for k, v in (("frontier_goal", plan.frontier_goal), ("leader_path", plan.leader_path))
                     if v is not None}  # fmt: skip
            back = replace(self.placement.package_move(round_, leader, move, debug), mode=plan.mode)
            if not self.repeats(vertices, back):
                return back, "retreat"
        plan = replan()
        if plan.termination is not None or not self.repeats(vertices, plan):
            return plan, None
        return self.placement.hold(round_, 0, plan.mode, None), "hold"

    def retreat(self, round_: Round) -> ConvoyMove | None:
        """Undo the latest move still on record (``convoy.retreat_move``), forgetting it."""
        # a move of less than MIN_STEP has nothing to walk back: skip it (retreat_move would
        # refuse it, and the older moves behind it would be forgotten)
        while self.issue11 and self._history and all(path_length(p) < MIN_STEP for p in self._history[-1][1]):
            self._history.pop()
        if not self._history:
            return None
        earlier, paths, edges = self._history.pop()
        placement = self.placement
        move = retreat_move(
            round_.positions, earlier, paths, placement.transit_range, placement.comm_model,
            placement.min_separation, edges, restore_gaps=not self.config.refuse_futile,
        )  # fmt: skip
        move = self.holding(move)
        if move is None:
            self._history.clear()  # an older move does not start where the pack stands now
        elif self.config.rewind_after > 0:  # with issue #11's fallback: on to where the pack is joined
            move = self._joined(round_, move)
        self.retreated = move is not None
        return move

    def _joined(self, round_: Round, move: ConvoyMove) -> ConvoyMove:
        """``move`` and the older recorded moves walked back in one checked step, up to the first
        start where no robot is tethered (``walkback.joined_back``): the loop retreats only from a
        tethered pack (``follow.py``) and, from a still tethered one, retreats again the next
        iteration, one recorded move each (issue #11, office 1876: 36 of 300 iterations)."""
        placement = self.placement
        reach = TETHER * placement.transit_range

        def far_enough(positions: Points2D) -> bool:
            return path_joined(positions, round_.roadmap.distances_from(positions), reach)

        joined, count = joined_back(move, reversed(self._history), placement.transit_range,
                                    placement.min_separation, placement.comm_model, far_enough)  # fmt: skip
        if count == 1 or self.holding(joined) is None:
            return move
        del self._history[len(self._history) - (count - 1) :]
        return joined

    def holding(self, move: ConvoyMove | None) -> ConvoyMove | None:
        """``move`` if each of its links holds under the comm model all the way (``links_hold``;
        always, for the disc: the moves argue their own distance bound), else None."""
        if move is None or links_hold(move.paths, move.edges, self.placement.comm_model):
            return move
        return None
