"""The pack planner's way out when nobody would move: the DFS from every other start robot.

**Creeps (``skip_creeps``, opt-in).** A plan in which no robot
moves ``MIN_STEP`` (0.25 units, about the tracking error of a halted robot) is a *creep*: the
pack ends where it stood, sees (almost) nothing new, and the next call finds the same map and
the same positions, so it plans the same creep again. A creep is a hold in all but name, yet
``still`` (a move of 1e-9) lets it pass for a move: the loop took a chain hop of 0.05 units,
or the first ``unstick`` root whose DFS placed one robot 0.03 units off where it stands, over
the later roots whose DFS moves the pack, and the pack idled for 14 iterations in a row
(issue #11, soak 11's dense 260², map 2929, N 14: the loop idled 45 iterations, then the
fallback walked 111 iterations of moves back). With the rule a creep counts as still: the
loop calls ``unstick``, and ``unstick`` goes on to the next root past a creep. It keeps the
first creep it met only when no root moves the pack (what it returned before), so the rule
changes a plan only where a root moves some robot ``MIN_STEP``; every plan it returns is one
the DFS built and checked (``Placement.dfs_plan``), so no link or spacing test is skipped.
Measured (ninth session): maze 2171 0.659 → 0.684, but dense 2929 0.714 → 0.618 (the pack moves
instead of creeping, sees as little, and the fallback walks the extra moves back), so it is not
the default.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.types import Points2D
from planner.convoy import MIN_STEP
from planner.interface import PackPlan
from planner.placement import HOP_FRACTIONS, Placement
from planner.round import Round, still


def creeping(plan: PackPlan, positions: Points2D) -> bool:
    """True when no robot of ``plan`` moves ``MIN_STEP`` from ``positions`` (a creep, or still)."""
    return bool(np.all(np.linalg.norm(plan.targets - positions, axis=1) < MIN_STEP))


def unstick(placement: Placement, round_: Round, held: PackPlan, skip_creeps: bool = False) -> tuple[PackPlan, bool]:
    """No robot would move: re-run the DFS from every other start robot in turn, then
    from every robot staying where it is while the others move; True when one moves.

    A pack can wedge itself, typically with a robot standing inside a known
    obstacle's inflation that nobody can lead out. Rooted at that robot the DFS
    lets it move first. If no root helps, the pack holds (and the stall counter
    and the blacklist move it on to another goal, or to "done").

    With ``skip_creeps`` a root whose plan only creeps is passed over (module docstring);
    the first creep is returned when no root moves the pack.
    """
    tried = held.start_robot
    robots = range(len(round_.positions))
    # every other start robot moving as usual, then every start robot staying put
    attempts = [(root, HOP_FRACTIONS) for root in robots if root != tried] + [(root, (0.0,)) for root in robots]
    settled = round_.settled
    creep: PackPlan | None = None
    for root, fractions in attempts:
        plan, _ = placement.dfs_plan(round_, start=root, fractions=fractions)
        if not still(plan, settled):
            if skip_creeps and creeping(plan, settled[: len(plan.targets)]):
                creep = plan if creep is None else creep
                continue
            # a fallback motion: the planner stays in the mode it is in
            return replace(plan, mode=held.mode, frontier_goal=held.frontier_goal, leader_path=held.leader_path), True
    if creep is not None:
        return replace(creep, mode=held.mode, frontier_goal=held.frontier_goal, leader_path=held.leader_path), True
    return held, False
