"""The line-abreast sweep: the pack moves as a line across the open (issue #11 item 4, ``sweep``).

**Why.** T_conn, the connected-swath bound (``sim/summary.py``), is what a pack gets that holds a
line of (N - 1) R_c across its motion: its scans sweep a swath (N - 1) R_c + 2 R_s wide. The DFS
(Algorithms 1-2) moves one start robot and places every child on a circle round its parent's new
position, so the pack seldom holds such a line: traced on paper-sparse N 5, its spread was 50-115
and it saw about 880 new cells per second in the open, against the bound's 1800.

**The move** (``sweep_plan``). Each DFS iteration (mode ``"dfs"``, no external nodes, a convex
comm model) also evaluates target formations that are a straight line of the N robots
perpendicular to a heading theta (``HEADINGS`` of them), spaced s (``SPACINGS`` of the link range),
centred on the pack's centroid advanced by L along theta (``ADVANCES`` of R_c) and shifted by
``SHIFTS`` of s along the line's own axis. Robots take the slots in their order along that axis,
so the line forms without robots crossing over, or in their order along the pack's principal axis
(both ways: a line that turns keeps its neighbours, where the order along the new axis is a tie);
the separation is checked exactly anyway. Each robot's path is the one straight segment from where
it stands to its slot.

**Safety.** A plan whose paths are all one segment is timed by the paper's straight solve
(``trajopt/straight.py``, tried first by ``trajopt.plan_motion``): p_i(t) = p_i(0) + v_i t, every
robot reaching its target at the same T, a common progress s = t / T along every segment; the
stage checks the result (``trajopt/check.py``) and only falls back to its NLPs or a cut prefix if
that check fails. Under that motion the offset of two robots is linear in s, so its norm is
convex: a pair within the link range at both ends is within it at every instant. A candidate is
admitted only when

* the graph of the pairs within the transit range where they stand and within the link range at
  the targets is connected; its spanning tree (from the DFS's start robot) is the plan's
  ``tree_edges``, so every tree link is within the transit range at every instant, the bound the
  stage holds (``sim/guard.move_transit_range``), and within the link range at the targets
  (``package`` asserts it). Why the transit range now: a line spaced the full link range ends a
  hair wider after tracking, and at the link range its next sweep would find no pair linked;
  the slack between the two margins is there for exactly that (``PlannerConfig.transit_margin``);
* every pair keeps min(min_separation, its gap now) at every instant: the closed-form minimum of
  |d0 + s (d1 - d0)| over s in [0, 1] (the rule of ``motion.spacing_kept`` and of the stage, which
  asks min(min_separation, the closest pair now));
* every target is in the map and clear of the inflated known obstacles, and every segment misses
  them (``Roadmap.is_clear``, ``segments_clear``: the tests the DFS's candidates and roadmap
  paths pass), and no segment brings the guard's footprint onto a known occupied cell
  (``walkback.guard_clear``), so the execution guard has nothing known to halt on.

Decision: the segments are *not* required to cross known-free cells only (as the squeeze's are).
L is R_c and more while the lidar sees R_s < R_c, so a sweep into the open always ends in unknown
ground; the DFS's own targets and paths are tested on the known obstacles in the same way, and a
wall seen on the way is the execution guard's to halt on (``sim/guard.py``), as for any DFS move.

**Choice.** A candidate is scored by the swath its scans sweep (``VisibilityGain.claim_path`` along
every segment, the union over the pack, as ``scoring.pack_gain`` does for the hop) per unit of its
longest segment (the straight move lasts longest / v_max); the DFS's own plan by the same measure
along its paths. The sweep replaces the DFS plan only when its rate is higher and its gain is at
least ``gain_threshold`` of a sensor disc, so it always sees something new. The clearance and
spacing tests run first, vectorised; the swath is traced only for the ``EVALUATED`` best admitted
candidates by the V at their targets (the gain memory's cached discs). Everything else (the mode
switch, Algorithm 3, the fallback, rewind, dash, squeeze) is untouched: the sweep only chooses
another admissible motion for an iteration the DFS would have moved.

**Measured** (twelfth session; ``python -m bench swath``, R_c 35, to 90 %). The six default rows,
iterations / sim s, off -> on: paper-sparse N 3 91/529 -> 86/419 (ratio 2.83 -> 2.24), N 5
83/505 -> 71/452, N 7 70/430 -> 57/345; paper-dense 113/655 -> 102/573, 92/593 -> 97/529,
94/588 -> 88/526. Map seeds 0-2, N 3 and 5 (12 runs): 1086/6671 -> 1090/5984, sim time lower in
each of the four groups, two runs slower by 12 %. The 24-draw soak (seed 5): 24 of 24 reach 90 %,
no violations, sum of iterations to 90 % 2007 -> 1996, sim time lower in 16 rows and higher in 7
(one by 26 %). In the open a sweep iteration sees about 800 new cells per second, a DFS one 430-500;
the lines also leave pockets that the pack fetches later. Without the advance of R_c / 2 (v2)
fewer lines are admitted round obstacles: 12 runs 1031/6241. Why it is not the default: the
gain is uneven over rows, and the planning wall time grows by a quarter to a half.

**Tried and reverted** (twelfth session, helper T; the same 12 runs, then the six rows; the rows
above are 5984 s and 2844 s). Each admits more lines or ranks them otherwise, and none beat them:
a robot whose slot or segment is blocked takes the farthest clear 3/4, 1/2 or 1/4 of its own
segment (bent lines: 6092 s, 2958 s; no run 10 % slower than the default, dense N 5 1617 -> 1513 s,
but sparse N 3 1326 -> 1417 s); or the nearest clear slot within half a spacing along the line
(6173 s, 2966 s); scoring every move, the DFS's too, by its gain less the unknown cells its swath
newly shuts in within 2 R_s of it (pockets; 6123 s at weight 1, 6174 s at 1/2; sparse N 5 1283 ->
1245 s but dense worse by up to 23 % a run), or only those touching no known wall (6002 s, 2812 s:
it seldom changes a choice), or the lines' only, not the DFS's (6130 s, 2998 s); tracing 12
candidates, not 24 (6374 s, 2983 s; a fifth less wall time).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from core.types import Edges, Points2D
from planner.convoy import MIN_STEP
from planner.interface import PackPlan
from planner.placement import Placement
from planner.round import Round, package
from planner.walkback import guard_clear

HEADINGS = 16
"""How many headings theta are tried, evenly from 0 deg."""

ADVANCES = (0.5, 1.0, 2.0, 3.0)
"""How far the line's centre moves along theta [R_c]."""

SPACINGS = (1.0, 0.75, 0.5)
"""The gap between neighbours on the line [link range]."""

SHIFTS = (0.0, -0.5, 0.5)
"""Offsets of the line's centre along its own axis [the spacing]."""

EVALUATED = 24
"""At most this many admitted candidates have their swath traced."""

TOLERANCE = 1e-9
"""Float slack of the link and spacing tests [map units]."""


def orders(positions: Points2D, axis: npt.NDArray[np.float64]) -> list[npt.NDArray[np.intp]]:
    """The slot orders tried for a line along ``axis``: the robots' order along it, and their order
    along the pack's principal axis both ways (a line that turns keeps its neighbours)."""
    centred = positions - positions.mean(axis=0)
    principal = np.linalg.svd(centred, full_matrices=False)[2][0] if len(positions) > 1 else axis
    along = np.argsort(centred @ principal, kind="stable")
    tried = [np.argsort(centred @ axis, kind="stable"), along, along[::-1]]
    return [order for i, order in enumerate(tried) if not any(np.array_equal(order, t) for t in tried[:i])]


def formations(positions: Points2D, comm_range: float, link_range: float) -> npt.NDArray[np.float64]:
    """``(M, N, 2)`` every candidate line's targets, robot by robot (module docstring) [map units]."""
    count = len(positions)
    centroid = positions.mean(axis=0)
    slot = np.arange(count) - (count - 1) / 2.0
    advances, spacings, shifts = np.array(ADVANCES), np.array(SPACINGS), np.array(SHIFTS)
    # (advance, spacing, shift) in the order of the nested loops, broadcast with the same float operations
    along = ((slot[None, None, :] + shifts[None, :, None]) * spacings[:, None, None] * link_range).reshape(-1, count)
    lines = []
    for theta in np.arange(HEADINGS) * (2 * np.pi / HEADINGS):
        ahead, axis = np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)])
        centres = centroid + (advances * comm_range)[:, None] * ahead  # (A, 2)
        block = centres[:, None, None, :] + (along[:, :, None] * axis)[None]  # (A, S * H, N, 2) by slot
        for order in orders(positions, axis):
            targets = np.empty_like(block)
            targets[:, :, order] = block
            lines.append(targets.reshape(-1, count, 2))
    return np.concatenate(lines)


def motion_kept(
    positions: Points2D, targets: npt.NDArray[np.float64], transit_range: float, link_range: float,
    min_separation: float,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """For ``(M, N, 2)`` candidate ``targets``: ``(M,)`` whether every pair keeps min(min_separation,
    its gap now) at every instant of the straight synchronous move, exactly, and ``(M, P)`` which
    pairs (``np.triu_indices(N, 1)``) are within ``transit_range`` now and ``link_range`` at the targets."""
    first, second = np.triu_indices(len(positions), k=1)
    start = positions[first] - positions[second]  # (P, 2)
    end = targets[:, first] - targets[:, second]  # (M, P, 2)
    along = end - start[None]
    squared = np.sum(along * along, axis=2)
    s = np.clip(-np.sum(start[None] * along, axis=2) / np.where(squared > 0.0, squared, 1.0), 0.0, 1.0)
    closest = np.linalg.norm(start[None] + s[..., None] * along, axis=2)
    start_gap = np.linalg.norm(start, axis=1)
    spaced = np.all(closest >= np.minimum(min_separation, start_gap)[None] - TOLERANCE, axis=1)
    linked = (start_gap[None] <= transit_range) & (np.linalg.norm(end, axis=2) <= link_range + TOLERANCE)
    return spaced, linked


def connected(count: int, linked: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """``(M,)`` whether the pairs in each row of ``(M, P)`` ``linked`` connect the pack (boolean
    matrix squaring, vectorised over the candidates)."""
    first, second = np.triu_indices(count, k=1)
    reach = np.zeros((len(linked), count, count))
    reach[:, first, second] = linked
    reach = np.minimum(reach + reach.transpose(0, 2, 1) + np.eye(count)[None], 1.0)
    for _ in range(int(np.ceil(np.log2(max(count, 2))))):
        reach = np.minimum(reach @ reach, 1.0)
    return np.all(reach[:, 0] > 0.0, axis=1)


def both_ends_tree(count: int, linked: npt.NDArray[np.bool_], root: int) -> Edges | None:
    """``(N - 1, 2)`` parent -> child edges of a spanning tree of the pairs in ``linked`` (over
    ``np.triu_indices(count, 1)``), from ``root``; None when they do not connect the pack."""
    first, second = np.triu_indices(count, k=1)
    graph = csr_matrix((np.ones(int(linked.sum())), (first[linked], second[linked])), shape=(count, count))
    if connected_components(graph, directed=False)[0] != 1:
        return None
    order, parent = breadth_first_order(graph, root, directed=False)
    return np.array([[parent[child], child] for child in order[1:]], dtype=np.int64).reshape(-1, 2)


def swath_rate(round_: Round, paths: list[Points2D]) -> tuple[float, float]:
    """What the scans along ``paths`` see of the unknown (the union, sensor discs) and that per unit
    of the longest path (0 when nobody moves)."""
    claimed = round_.gain.claimed()
    for path in paths:
        round_.gain.claim_path(path, claimed)
    gain = round_.gain.disc_share(int(np.count_nonzero(claimed)))
    longest = max(float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) for p in paths)
    return gain, gain / longest if longest >= MIN_STEP else 0.0


def admitted(
    placement: Placement, round_: Round
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.intp]]:
    """Every candidate line's ``(M, N, 2)`` targets, ``(M, P)`` its pairs
    linked at both ends, and the indices of the candidates that pass every vectorised test of the
    module docstring (the guard's footprint test is left to the chosen one)."""
    positions, ranges = round_.positions, placement.ranges
    count = len(positions)
    targets = formations(positions, placement.spec.comm_range, ranges.link_range)
    clear = round_.roadmap.is_clear(targets.reshape(-1, 2)).reshape(len(targets), count).all(axis=1)
    moves = np.linalg.norm(targets - positions[None], axis=2).max(axis=1) >= MIN_STEP
    spaced, linked = motion_kept(positions, targets, ranges.transit_range, ranges.link_range, ranges.min_separation)
    chosen = np.flatnonzero(clear & moves & spaced)
    chosen = chosen[connected(count, linked[chosen])]
    if len(chosen):
        starts = np.repeat(positions[None], len(chosen), axis=0).reshape(-1, 2)
        segments = round_.roadmap.segments_clear(starts, targets[chosen].reshape(-1, 2))
        chosen = chosen[segments.reshape(len(chosen), count).all(axis=1)]
    return targets, linked, chosen


def sweep_plan(placement: Placement, round_: Round, dfs: PackPlan) -> PackPlan | None:
    """The best admitted sweep when it sees more per second of motion than ``dfs`` (module
    docstring), packaged on ``round_``; None otherwise (``round_`` is then left as it was)."""
    positions = round_.positions
    count = len(positions)
    if round_.node_count or count < 2 or not placement.comm_model.convex or dfs.mode != "dfs":
        return None
    targets, linked, chosen = admitted(placement, round_)
    if not len(chosen):
        return None
    # the swath is traced for the best few by the V at their targets per unit of their longest segment
    longest = np.linalg.norm(targets[chosen] - positions[None], axis=2).max(axis=1)
    stops = round_.gain(targets[chosen].reshape(-1, 2)).reshape(len(chosen), count).sum(axis=1)
    ranked = chosen[np.lexsort((chosen, -stops / longest))][:EVALUATED]
    _, dfs_rate = swath_rate(round_, [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in dfs.paths[:count]])
    scored = []
    for index in ranked.tolist():
        paths = [np.stack([positions[r], targets[index, r]]) for r in range(count)]
        gain, rate = swath_rate(round_, paths)
        if rate > dfs_rate and gain >= placement.config.gain_threshold:
            scored.append((-rate, index, paths))
    root = dfs.start_robot if dfs.start_robot is not None else 0
    for _, index, paths in sorted(scored, key=lambda item: (item[0], item[1])):
        if not guard_clear(round_.belief, paths, placement.spec.robot_radius):
            continue
        tree = both_ends_tree(count, linked[index], root)
        assert tree is not None  # ``connected`` said so
        round_.reset()
        for robot in range(count):
            round_.assign(robot, targets[index, robot], paths[robot])
        return package(round_, root, "dfs", None, tree, placement.ranges.link_range)
    return None
