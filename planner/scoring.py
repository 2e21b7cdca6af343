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

**The swath, not the stops** (``swath_gain``, opt-in since the eleventh session). The lidar scans every
few physics steps on the way (``sim/loop.py``), so what a move adds is the union of the swaths its
paths sweep, a capsule of radius R_s round each path, not of the discs where the robots stop.
Scored by the stops, a 2 R_c hop looks no better than an R_c hop ending in the same unknown, and a
child that stops inside the swath its parent sweeps on the way looks as good as one beside it,
though its disc will be known by the time it gets there: the pack files along in a column, and its
swath is one disc wide instead of (N - 1) R_c + 2 R_s (the bound T_conn). With ``swath_gain`` a
placed robot claims the cells its scans see along its whole path (``VisibilityGain.claim_path``),
the start robot's hop is scored by the union of the swaths of the whole pack translated by it, and
with ``"paths"`` a child's candidate counts what its own path's scans would add (``fresh_path``;
``"hop"``: its stop's disc, as before). This is the same V, exact per ray on the known map,
evaluated where the sensor really works; it still only chooses among admissible candidates, so no
safety argument changes. It prices the pack as one body (the union of everyone's swath), so it is
off with external nodes like the keys above (it needs ``union_gain``'s claims, which ``Round``
keeps only without nodes). Measured over map seeds 0-2, paper-sparse and paper-dense, N = 3 and 5
(12 runs, iterations to 90 % / sim s; ``"off"``: 1086 / 6671): ``"paths"`` 1012 / 6342, ``"hop"``
1038 / 6460; the children's paths alone (hop by its stops) 1102 / 6634; the hop by swath per hop
length 1189 / 6230. The cost: a child's candidates are scored by tracing the scans along each
path, so ``"paths"`` plans more slowly (the 24-draw soak's wall time 710 -> 1227 s). Why it is
not the default: two of the 12 runs got slower by more than 5 % and two of the 24 soak draws by 20
or more iterations (README "Coverage speed").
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
    (``hop_gain = "pack"``) [sensor discs]: at the stops, or with ``swath_gain`` along the whole
    translation. It prices a direction by the pack's swath, not by one robot's disc."""
    robots = [start] + [r for r in range(round_.robot_count) if r != start]
    if round_.swath_gain != "off":  # the swath: every cell the scans see on the way
        scores = np.zeros(len(candidates))
        for index, shift in enumerate(candidates - round_.positions[start]):
            claimed = round_.gain.claimed()
            for robot in robots:
                spot = round_.positions[robot] + shift
                round_.gain.claim_path(np.stack([round_.positions[robot], spot]), claimed)
            scores[index] = round_.gain.disc_share(int(np.count_nonzero(claimed)))
        return scores
    spots = round_.positions[robots][None, :, :] + (candidates - round_.positions[start])[:, None, :]
    added = round_.gain.added(spots)  # (M, N), in the robot order the union is built in
    scores = np.zeros(len(candidates))
    for column in added.T:  # summed robot by robot, so a score is the same float in any batch
        scores += column
    return scores


def candidate_metric(
    travel_price: str, round_: Round, candidates: Points2D, distance: npt.NDArray[np.float64],
    swept: dict[int, Points2D] | None = None,
) -> npt.NDArray[np.float64]:
    """``(M,)`` Algorithm 2's score of each candidate (V as ``Round.fresh_gain``: ``union_gain``;
    for the candidates in ``swept``, by index, what the scans along that path add: ``swath_gain``).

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
