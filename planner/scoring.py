"""How Algorithms 1-2 score the admissible candidates for coverage speed (issue #11 item 4).

The paper scores the start robot's hop by its own V and a child's candidate by M = V / d.
These scores answer what the pack as a whole gains per unit of time instead (``PlannerConfig``:
``union_gain``, ``travel_price``, ``hop_gain``): the pack waits for its slowest robot, and two
robots that see the same cells see them once. They only choose among candidates that
``planner/placement.py`` has already admitted, so no safety argument depends on them.

Since the tenth session the default scores Algorithms 1-2 by what the
pack as a whole gains per unit of time (``union_gain``, ``travel_price = "rate"``, ``hop_gain =
"pack"``, ``keep_formation``) and offers the start robot a hop of ``hop_scale = 2`` link ranges
besides R_c (``hop_rings``). Why: an iteration lasts as
long as its longest path, so the paper's M = V / d, which prices each child by its own path,
sends children round to the other side of the pack (traced on paper-sparse N = 3, map seed 1:
70 of 112 iterations had a path over 1.3 hops, 150 s of the 570 s waiting for them); with
these keys 12 of 91 do. The longer hop halves the iterations in the open, where the
scans along the way (the sensor works in transit) see the swath the hop crosses, and the
children still follow round their parent's new position under every check of ``placement.py``.
Measured over map seeds 0-2 on paper-sparse and paper-dense, N = 3 and 5 (the sums fell in each
of the four groups, iterations and sim time; README "Coverage speed"). The keys only choose
among admissible candidates (and the hop's radius): every safety argument stands as it was.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.types import Points2D
from planner.gain import metric_gain
from planner.round import Round


def pack_gain(round_: Round, start: int, candidates: Points2D) -> npt.NDArray[np.float64]:
    """``(M,)`` for each hop of ``start`` to one of ``(M, 2)`` ``candidates``: the union of the
    unknown cells the whole pack would see if every robot moved by the same hop
    (``hop_gain = "pack"``) [sensor discs]. It prices a direction by the swath the pack
    sweeps, not by one robot's disc."""
    robots = [start] + [r for r in range(round_.robot_count) if r != start]
    scores = np.zeros(len(candidates))
    for index, shift in enumerate(candidates - round_.positions[start]):
        claimed = round_.gain.claimed()
        for robot in robots:
            spot = round_.positions[robot] + shift
            if round_.swept_gain:  # the swath: every cell its scans see on the way
                round_.gain.claim_path(np.stack([round_.positions[robot], spot]), claimed)
            else:
                scores[index] += round_.gain.fresh(spot[None], claimed)[0]
                round_.gain.claim(spot, claimed)
        if round_.swept_gain:
            scores[index] = round_.gain.disc_share(int(np.count_nonzero(claimed)))
    return scores


def candidate_metric(
    travel_price: str, round_: Round, candidates: Points2D, distance: npt.NDArray[np.float64],
    swept: dict[int, Points2D] | None = None,
) -> npt.NDArray[np.float64]:
    """``(M,)`` Algorithm 2's score of each candidate (V as ``Round.fresh_gain``: ``union_gain``).

    ``"path"``: the paper's M = V / d. ``"move"``: M = V / max(d, D), D the longest path
    placed so far: the move lasts that long anyway. ``"rate"``: the plan's gain per unit of
    travel with the candidate, (G + V) / max(d, D), G what the robots placed so far see:
    a detour that makes the whole pack wait is worth it only for what it adds to all of it.
    """
    fresh = round_.fresh_gain(candidates)
    if swept is not None and round_.claimed is not None:
        for index, path in swept.items():
            fresh[index] = round_.gain.fresh_path(path, round_.claimed)
    if travel_price == "path":
        return metric_gain(fresh, distance)
    longest = round_.longest_travel()
    if travel_price == "move":
        return metric_gain(fresh, distance, longest)
    return metric_gain(round_.placed_gain() + fresh, distance, longest)


def spreads(round_: Round) -> bool:
    """Whether these keys and the long hop apply (``union_gain``, ``travel_price``, ``hop_gain``,
    ``keep_formation``, ``hop_scale``, ``hop_rings``, and ``scrap_goals`` in ``planner/goal.py``): not with
    external nodes.

    Why: they price the pack as one body that translates over open ground (its swath, its slowest
    robot, a hop of 2 R_c); a pack tied to a base station cannot translate as one (the base stays,
    or drives its own route), and its DFS is rooted at the node and walked from it again
    (``planner/placement.py``). With nodes the paper's scoring and hop stay, so the fixed-base
    baseline and the base scenarios plan as before (as with the scrap rule, ``PackPlanner._scraps``).
    """
    return not round_.node_count
