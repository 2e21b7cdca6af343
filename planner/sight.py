"""The pack planner under the wall-aware comm models (issue 15): why no link breaks, why the run ends.

Under line of sight or path loss the pack plans with ``core.comm.KnownSightModel`` on the
belief: a link holds only if it is at most R_c long and runs through cells known FREE with
a two-cell FREE margin, so no wall the pack has not seen can fall between two linked
robots (``core/radio.py`` argues it; the path-loss models plan the same way, since a
known-clear link within R_c passes through no wall at all).

**Safety** (the pack is never split under the true walls). Every move is checked under
that model at every instant of its synchronous schedule refined to ``motion.MODEL_GAP``:
the DFS and chain candidates (``motion.admissible_motions``), the convoy step
(``convoy.convoy_move``), the gather, the merge's bridge and the retreat
(``motion.links_hold``), the draw-in (``Placement.contract``); the trajectory stage's
checker asks the same model again before execution. A move that fails is not made.

**Liveness** (every run ends). The disc's moves (chain, convoy, gather, merge) still make
progress whenever their links hold. Under line of sight they often do not: a chord
between two robots on a bent trail cuts the corner the trail goes round, near the
frontier it passes unknown cells, and a robot can be linked to the others through a gap
that the roadmap's inflated obstacles close. Five rules keep such a pack from standing
still for good (each found by hypothesis as a draw of ``tests/planner/test_radio_liveness.py``):

1. *The convoy shortens its step until every chain link holds* (``convoy_move``'s
   ``model``). The links hold where the chain stands, so the short steps that stop before
   the corner (or the unknown) are taken. Draw 753513: the full step cut a corner, the
   gather that followed was undone by the next DFS, back and forth.
2. *A pack that cannot even draw in walks back* its last move (:func:`walk_back_when_held`,
   ``MoveMemory.retreat``, re-checked under the model of today's belief), not only when it is
   tethered by the disc's rule (no path within two transit ranges). A robot linked round a
   corner, or through a gap the inflated roadmap closes, can be neither chained nor gathered,
   and the move that brought it there is the one motion known to lead back. Draw 221: the
   pack held still in frontier mode for good at 65 % of its footprint.
3. *The no-repeated-move rule is always on* (:func:`wall_aware_config`: ``refuse_repeats``,
   ``planner/repeats.py``), so a chain hop and the retreat that undoes it cannot alternate
   on an unchanged map. Draw 62020.
4. *No merge* (``planner/merge.py``, which that rule would turn on). A pack split by paths
   but linked under line of sight is linked through a gap the inflation closes, or round a
   corner, not through a wall; the merge walks one group the long way round, away from the
   gap, until its one bridge fails, and leaves it on the far side (the merge and the
   retreat then alternate, the repeat rule refuses both, and the pack holds until every goal
   has failed: draws 538143 and 726442). Walking back the way it came (rule 2) is shorter.
5. *No rewind fallback* (``planner/rewind.py``, issue #11's, on for the disc). Its gather and
   the rewind steps it leaves to the trajectory stage keep links in range, not in sight:
   with it on, draw 1682 of the random-world property was split by a true wall at 52 instants.

With them every iteration either moves the pack by a checked move somewhere it has not
moved from since the map last grew, or holds; a hold spends one of finitely many goal
attempts (the K rule fails a goal whose leader makes no progress, ``blacklist_after``
failures blacklist it, and the blacklist ends in "no reachable frontier" or "every
reachable frontier failed", ``planner/goal.py``), so the run ends. **Tested, not proved:**
that such an end leaves no cell unknown that a robot's footprint could reach. A frontier
behind a gap wide enough for a robot but whose links the known-clear margin refuses, or a
retreat history used up before the pack is out, would leave cells unknown; so does a
chain hop that puts the robots inside the inflation of a wall seen only after it (no goal
is then reachable from where they stand, and the planner says "no reachable frontier":
draw 258, kept as a strict xfail). ``tests/planner/test_radio_liveness.py`` checks safety
and the end on a fixed set of random worlds, and the honest end on the draws named here.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from core.comm import DiscModel
from planner.config import PlannerConfig
from planner.convoy import ConvoyMove
from planner.interface import PackPlan
from planner.round import Round, still
from planner.spec import PackSpec

if TYPE_CHECKING:
    from planner.repeats import MoveMemory


def wall_aware_config(config: PlannerConfig, spec: PackSpec) -> PlannerConfig:
    """Rule 3: ``config`` with the no-repeated-move rule on under a wall-aware model (unless the
    broader ``refuse_futile``, which includes it, is on); ``config`` itself for the disc.

    Also rule 5: issue #11's liveness fallback (``planner/rewind.py``) is off under a wall-aware
    model: its gather and the rewind steps it leaves to the trajectory stage are checked on
    distances only, so a link they keep in range can still cross a wall (a random line-of-sight
    world split the pack at 52 instants with it on); the rules here are what liveness rests on."""
    if spec.comm_model == DiscModel.name:
        return config
    repeats = config.refuse_repeats or not config.refuse_futile
    return replace(config, refuse_repeats=repeats, rewind_after=0)


def walk_back_when_held(memory: MoveMemory, round_: Round, plan: PackPlan) -> ConvoyMove | None:
    """Rule 2: the last move walked back (checked) when the draw-in ``plan`` moves nobody under a
    wall-aware model; None for the disc (``plan`` stands), or when there is nothing to walk back."""
    if memory.placement.comm_model.convex or not still(plan, round_.positions):
        return None
    return memory.retreat(round_)
