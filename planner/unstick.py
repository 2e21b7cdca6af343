"""The pack planner's way out when nobody would move: the DFS from every other start robot."""

from __future__ import annotations

from dataclasses import replace

from planner.interface import PackPlan
from planner.placement import HOP_FRACTIONS, Placement
from planner.round import Round, still


def unstick(placement: Placement, round_: Round, held: PackPlan) -> tuple[PackPlan, bool]:
    """No robot would move: re-run the DFS from every other start robot in turn, then
    from every robot staying where it is while the others move; True when one moves.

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
        plan, _ = placement.dfs_plan(round_, start=root, fractions=fractions)
        if not still(plan, round_.settled):
            # a fallback motion: the planner stays in the mode it is in
            return replace(plan, mode=held.mode, frontier_goal=held.frontier_goal, leader_path=held.leader_path), True
    return held, False
