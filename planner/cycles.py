"""The liveness fallback's cycle rule (issue #11): start the fallback before K flat iterations
when the planner's loop is repeating itself.

``Rewind`` (``planner/rewind.py``) waits for K = ``rewind_after`` iterations in which the known
cells grew by less than ``growth``. A pack caught in a hop and the retreat that undoes it spends
those K iterations in the repetition (office 510², map seed 1876: 18 iterations of chain and
retreat in turn before the fallback; dense 302², map seed 2955: 33 of unstick and retreat).
``Rewind._erase_loops`` sees each round of such a cycle: the pack stands again where a recorded
move started, and the moves since form a loop. ``CycleRule`` counts the loops of two or more
moves that ended on a map grown by less than ``growth`` since their first move; ``loops`` of
them start the fallback.

Why this is a cycle and not slow progress: the loop's plan is a function of the map, the
positions and its counters; a pack back where it stood, on the same map, has had the loop's own
ways out (a goal that fails, Algorithm 3 taking over) act once already, and is repeating. A loop
of one move (a move cut at its start) is left to the window; a plan that moves nobody is never
recorded, and is ``HoldRule``'s (below). ``loops`` is the least number of
loops of two moves that last longer than ``stall_iterations``, the loop's own patience with a
goal that does not get closer (``goal.py``): its goal failure, its own way out of a cycle, has
had its turn first (with 2 loops, 4 iterations, the rule pre-empted a cycle the loop was about
to leave on office 459², map seed 3989, and the fallback then rewound for 40 iterations). The rule fires at most once
per growth of the map: a fallback that hands back on a flat map is not restarted every few
iterations, the window of K rules again. Liveness is unchanged: the fallback argues its own end
from wherever it starts (``planner/rewind.py``), and the rule only starts it.
"""

from __future__ import annotations


class CycleRule:
    """Counts the flat loops of the planner's loop between growths of the map.

    Args:
        growth: the growth of the known cells that counts as progress (``Rewind.growth``) [cells].
        stall_iterations: the loop's K (``PlannerConfig.stall_iterations``); ``loops`` flat loops,
            ``stall_iterations // 2 + 1``, start the fallback (module docstring).
    """

    def __init__(self, growth: float, stall_iterations: int) -> None:
        self.growth = growth
        self.loops = stall_iterations // 2 + 1
        self._returns: list[int] = []  # known cells at each flat loop's end
        self._fired_at = -1  # known cells when the rule last fired

    def returned(self, first_known: int, moves: int, known: int) -> None:
        """The pack stands where a recorded move planned with ``first_known`` known cells started,
        ``moves`` recorded moves ago, with ``known`` known cells now (``first_known`` < 0: unknown)."""
        if moves >= 2 and 0 <= first_known and known - first_known < self.growth:
            self._returns.append(known)

    def cycling(self, known: int) -> bool:
        """True, once per growth of the map, when ``loops`` flat loops ended since it last grew."""
        self._returns, fired = _once_per_growth(self, self._returns, self.loops, known)
        return fired


class HoldRule:
    """The fallback's hold rule (issue #11): start the fallback when the planner's loop has held
    every robot ``stall_iterations + 1`` times in a row on a map grown by less than ``growth``.

    Traced on dense 405², map seed 7308, N 2, R_c 29, R_s 10 (soak 5 row 44): the leader reached
    its goal at iteration 48, the next goal was 10 units on, and the pair could neither chain,
    convoy, gather, merge nor retreat toward it; the loop held both robots for 15 iterations
    (49 to 63), the K = 15 window ran out, and the fallback's rewind and convoy explored the goal
    in 3 iterations. The cycle rule above never sees a hold: a plan that moves nobody is not recorded.

    Why a hold repeats: the loop's plan is a function of the map, the positions and its counters.
    A hold sees nothing new, so the next call has the same map and positions; only the goal's
    stall counter moves (``goal.py``), which orders the chain and the convoy (``follow.py``: the
    chain first at stall 0, the convoy first after). After ``stall_iterations`` holds the goal
    fails, and the next call asks the DFS and chooses a goal afresh: with ``blacklist_after``
    failures needed to blacklist it, the same goal unless another one is better, and the same
    holds again. So ``stall_iterations + 1`` holds in a row have given every way out of the loop
    its turn (both orders, a goal failure, the DFS after it, the new choice); further holds repeat
    until the blacklist acts after ``blacklist_after * stall_iterations`` of them, the same as K.
    In DFS mode ``stall_iterations`` holds hand over to Algorithm 3, whose plan is the next call's.
    With ``refuse_futile`` a hold already fails the goal at once (``PackPlanner._futile``), so the
    premise does not hold and the rule is off (``PackPlanner.plan``). As the cycle rule, it fires
    at most once per growth of the map (a fallback that hands back on a
    flat map is not restarted; the window of K rules again) and only starts the fallback: safety
    (every move checked as before) and liveness are the fallback's own (``planner/rewind.py``).

    Args:
        growth: the growth of the known cells that counts as progress (``Rewind.growth``) [cells].
        stall_iterations: the loop's K (``PlannerConfig.stall_iterations``).
    """

    def __init__(self, growth: float, stall_iterations: int) -> None:
        self.growth = growth
        self.holds = stall_iterations + 1
        self._held: list[int] = []  # known cells at each hold of the loop's current run of holds
        self._fired_at = -1  # known cells when the rule last fired

    def planned(self, held: bool, known: int) -> None:
        """The loop planned on a map of ``known`` cells; ``held``: its plan moves no robot."""
        self._held = [*self._held, known] if held else []

    def holding(self, known: int) -> bool:
        """True, once per growth of the map, after ``holds`` holds in a row over which it grew by < ``growth``."""
        self._held, fired = _once_per_growth(self, self._held, self.holds, known)
        return fired


def _once_per_growth(rule: CycleRule | HoldRule, events: list[int], needed: int, known: int) -> tuple[list[int], bool]:
    """The rules' shared gate: the ``events`` (known cells at each) within ``rule.growth`` of
    ``known``, and whether ``needed`` of them fire the rule, at most once per growth of the map."""
    events = [at for at in events if known - at < rule.growth]
    if len(events) < needed or (rule._fired_at >= 0 and known - rule._fired_at < rule.growth):
        return events, False
    rule._fired_at = known
    return [], True
