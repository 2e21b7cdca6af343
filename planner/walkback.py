"""Walking a recorded move back robot by robot, when the whole pack cannot walk it back at once.

``convoy.retreat_move`` walks every robot back along its recorded path on one synchronous
schedule (each robot covers the same fraction of its path). When the forward move was timed by
the trajectory stage, or cut short by a halt, that schedule can stretch a link or bring two
robots too close, and the stage often finds no other timing either (office soak draws 0:3 and
1:15 of the README: the rewind step was planned again and again and hardly moved). ``split_back``
breaks such a step up: robots join the step one after another while the others stand, each
along its shortest known path to where the move started (the recorded path may cross an
obstacle seen since), as far as the links and the spacing allow, in passes over the robots (one
refused alone may walk once a neighbour walks with it); first the whole pack at once on the
synchronous schedule of these shortest paths, when that holds.

**Safety.** Each candidate step keeps a tree of its own (``step_tree``): the minimum spanning
tree of the pairs' longest gaps over the step, among the pairs that hold at every sample (and that
the comm model links where the step starts and ends). If any one tree holds over the whole step,
this one does; the tree of a recorded move need not hold after the pack left it, and the tree of
where the pack stands now need not hold where it heads (a configuration it stood in on another
tree). The step is checked on its synchronous samples as ``retreat_move`` checks its own, then
exactly (the stage cuts at the first instant, not at a sample), but stricter at the end (every
tree link within ``max(transit_range, its length now)``: a part-way stop is no configuration the
pack stood in; no two robots closer than ``min_separation`` or than they stand now); robots
standing still make the synchronous schedule the only timing that matters for their links, so
the trajectory stage's synchronous fallback is feasible and the step is carried out.

**Progress.** Each step walks at least one robot ``MIN_STEP`` along a shortest path to its start
(or returns None; the passes over the robots end, since each robot's fraction only grows, over
the finitely many ``FRACTIONS``), so on an unchanged map the sum of the robots' path distances to their starts
falls by ``MIN_STEP`` per step and the pack reaches the move's start, where the rewind pops it,
in finitely many steps, or the step is refused (None): no robot can walk even a quarter of
its way back alone.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import pdist, squareform

from core.comm import CommModel
from core.grid import FOOTPRINT_SLACK, cells_of, disc_offsets
from core.polyline import path_length, point_along
from core.types import Point2D, Points2D
from planner.belief import OCCUPIED, BeliefMap
from planner.convoy import MIN_STEP, ConvoyMove, best_chain, retreat_move
from planner.motion import longest_gap, near_misses, spacing_kept, synchronous_samples_of
from planner.paths import Roadmap, SourceDistances

FRACTIONS = (1.0, 0.5, 0.25)
"""Fractions of a robot's reversed path tried, longest first."""


def bottleneck_tree(positions: Points2D) -> np.ndarray:
    """``(E, 2)`` the Euclidean minimum spanning tree of ``positions``: its longest link is the
    shortest that any spanning tree can have, so if any tree of links that hold spans the pack now,
    every link of this one holds too (a recorded move's tree need not hold where the pack stands)."""
    positions = np.asarray(positions, dtype=np.float64)
    gaps = np.maximum(np.linalg.norm(positions[:, None] - positions[None], axis=2), 1e-9)
    np.fill_diagonal(gaps, 0.0)
    tree = minimum_spanning_tree(gaps).tocoo()
    return np.column_stack([tree.row, tree.col]).astype(np.int64).reshape(-1, 2)


def step_tree(paths: list[Points2D], transit_range: float, model: CommModel | None = None) -> np.ndarray | None:
    """``(E, 2)`` a spanning tree whose every link holds at every synchronous sample of ``paths``
    (within ``transit_range``, or, for a link already longer, within its length now and the longest
    link of the tree of now) and, with ``model``, links its pair under the comm model where the
    step starts and where it ends, or None if no tree does.

    It is the minimum spanning tree of the pairs' longest gaps over the step, among the pairs that
    hold: if any one tree holds over the whole step, this one does, and its longest link is the
    shortest any such tree can have. The tree of where the pack stands now (``bottleneck_tree``) is
    not it: the configuration a walk back heads for is one the pack stood in on another tree, and
    a link of the tree of now may be far past the range there (soak 5 draw 23, dense 8476: link 1-8
    at 8 now, 86 at the recorded start), so every step toward it was refused at its end and the
    rewind crept robot by robot at halving fractions, 50 iterations for 14 moves (issue #11)."""
    samples = synchronous_samples_of(paths)  # (N, S, 2)
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=3)  # (N, N, S)
    longest = gaps.max(axis=2)
    # a link past the range may stay as long as it is, but not past the longest link the pack
    # needs now: no tree is allowed a longer link than the tree of now has (``bottleneck_tree``)
    needed = max((float(gaps[u, v, 0]) for u, v in bottleneck_tree(samples[:, 0])), default=0.0)
    holds = longest <= np.maximum(transit_range, np.minimum(gaps[..., 0], needed)) + 1e-9
    if model is not None:  # a wall-aware model: no link through a wall at either end
        holds &= _linked(samples[:, 0], model) & _linked(samples[:, -1], model)
    weights = np.where(holds, np.maximum(longest, 1e-9), 0.0)  # 0: no edge
    np.fill_diagonal(weights, 0.0)
    tree = minimum_spanning_tree(weights).tocoo()
    if tree.nnz < len(paths) - 1:
        return None
    return np.column_stack([tree.row, tree.col]).astype(np.int64).reshape(-1, 2)


def _linked(points: Points2D, model: CommModel) -> np.ndarray:
    """``(N, N)`` whether ``model`` links each pair of ``points``."""
    distances = pdist(points)
    return np.asarray(squareform(np.asarray(model.margin_of(model.pair_costs(points, distances))) >= 0.0))


def split_back(
    positions: Points2D,
    back_paths: list[Points2D],
    transit_range: float,
    min_separation: float,
    model: CommModel | None = None,
) -> ConvoyMove | None:
    """The whole pack along its ways back at once (1, 1/2, 1/4 of each), else the robots that can
    walk back alone, one after another (robot order), each as far as it can.

    Args:
        positions: ``(N, 2)`` where the robots stand now [map units].
        back_paths: each robot's way back from where it stands (a robot already back, or with no
            way, has a path of no length) [map units].
        transit_range: the longest a link may get while moving [map units].
        min_separation: the least distance between two robots [map units].
        model: the comm model a tree link must hold under where the step starts and ends.

    Returns:
        A move in which the chosen robots walk and the rest stand, on a tree that holds over the
        whole step (``step_tree``), or None if no robot can walk ``MIN_STEP`` back alone.
    """
    positions = np.asarray(positions, dtype=np.float64)
    lengths = [path_length(back) for back in back_paths]
    for fraction in FRACTIONS:  # first the whole pack at once, if the schedule allows
        if max(lengths) * fraction < MIN_STEP:
            break
        paths = [point_along(back, length * fraction)[1] for back, length in zip(back_paths, lengths, strict=True)]
        edges = step_tree(paths, transit_range, model)
        if edges is not None and _holds(paths, edges, transit_range, min_separation):
            return _move(paths, edges)
    paths = [positions[i][None].copy() for i in range(len(positions))]
    kept: np.ndarray | None = None
    taken = [0.0] * len(back_paths)  # the fraction of its way each robot walks in this step
    grew = True
    while grew:  # passes until none walks further: a robot refused alone may walk with a neighbour
        grew = False
        for robot, back in enumerate(back_paths):
            for fraction in FRACTIONS:
                if fraction <= taken[robot] or lengths[robot] * fraction < MIN_STEP:
                    break
                trial = [*paths[:robot], point_along(back, lengths[robot] * fraction)[1], *paths[robot + 1 :]]
                edges = step_tree(trial, transit_range, model)
                if edges is not None and _holds(trial, edges, transit_range, min_separation):
                    paths, kept, taken[robot], grew = trial, edges, fraction, True
                    break
    return None if kept is None else _move(paths, kept)


Leg = tuple[Points2D, list[Points2D], np.ndarray]
"""A recorded move: where the robots stood, each one's path from there, the tree it kept."""


def joined_back(
    first: ConvoyMove,
    older: Iterable[Leg],
    transit_range: float,
    min_separation: float,
    model: CommModel,
    far_enough: Callable[[Points2D], bool],
    clear: Callable[[list[Points2D]], bool] | None = None,
) -> tuple[ConvoyMove, int]:
    """``first`` (the latest recorded move walked back, checked by its caller) joined with the
    walk back of the recorded moves before it (``older``, newest first), while the pack would stand
    where ``far_enough`` is False; and how many recorded moves the step walks back (1: ``first``).

    A walk back one recorded move per iteration takes as many iterations as the pack made moves
    into a dead end or a tether: 38 moves in 75 iterations of office 1876 (issue #11), each move
    one DFS hop, seeing nothing, while the loop failed goal after goal on the way. Every
    configuration on the way is one the pack stood in, so the joined step ends at the first
    recorded start from which the pack's own moves can take over (``far_enough``: joined, or a
    chain forms), in one iteration.

    **Safety.** Each robot's path is its recorded paths reversed, one after another (each leg as
    ``convoy.retreat_move`` builds it from where the previous leg ends); the whole step must hold
    on its own spanning tree (``step_tree``: every link within the range at every synchronous sample,
    and linked under ``model`` where it starts and ends) and exactly (``_holds``: every tree link
    within ``max(transit_range, its length now)`` at every instant, no pair closer than
    ``min(min_separation, its gap now)``), as a step of ``split_back`` must; the legs' own trees
    are not used (the robots cover their joined paths at one rate, not leg by leg). ``clear``
    refuses joined paths the caller's obstacle test refuses. A leg that fails any test ends the
    joining before it: the step is then the longest checked one, at least ``first``.
    """
    move, count = first, 1
    for earlier, paths, edges in older:
        if far_enough(move.targets):
            break
        if all(path_length(path) < MIN_STEP for path in paths):
            count += 1  # a creep: nothing to walk back, and the older moves still lead here
            continue
        here = move.targets
        leg = retreat_move(here, earlier, paths, transit_range, model, min_separation, edges, restore_gaps=False)
        if leg is None:
            break
        joined = [np.vstack([mine, theirs[1:]]) for mine, theirs in zip(move.paths, leg.paths, strict=True)]
        tree = step_tree(joined, transit_range, model)
        if tree is None or not _holds(joined, tree, transit_range, min_separation):
            break
        if clear is not None and not clear(joined):
            break
        move, count = _move(joined, tree), count + 1
    return move, count


def chain_forms(roadmap: Roadmap, positions: Points2D, goal: Point2D, transit_range: float) -> bool:
    """Whether a chain (``convoy.best_chain``) strings every robot toward ``goal`` from ``positions``
    on the known map: the rewind's test of a sound configuration, at a start the pack stood in.

    False when no robot has a route to ``goal`` from there (walls seen since the pack stood there
    can cut it off): ``best_chain`` needs a head with a route.
    """
    distances = roadmap.distances_from(positions)
    to_goal = distances.to_all(np.asarray(goal).reshape(1, 2))[0][:, 0]
    if not np.isfinite(to_goal).any():
        return False
    return not best_chain(positions, distances, int(np.argmin(to_goal)), goal, transit_range).left_out


def _move(paths: list[Points2D], edges: np.ndarray) -> ConvoyMove:
    targets = np.array([path[-1] for path in paths])
    return ConvoyMove(targets, paths, np.asarray(edges, dtype=np.int64).reshape(-1, 2), 0.0)


def _holds(paths: list[Points2D], edges: np.ndarray, transit_range: float, min_separation: float) -> bool:
    """Every link of ``edges`` within ``max(transit_range, its length now)`` and no pair
    closer than ``min(min_separation, its distance now)`` at every instant of the synchronous
    schedule: first at its samples, then exactly (``motion.longest_gap``, and ``spacing_kept`` on
    the pairs the samples leave room for a dip): the trajectory stage cuts a step at the first
    instant it breaks either, and a step cut at its start is no step (issue #11)."""
    samples = synchronous_samples_of(paths)  # (N, S, 2)
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=3)  # (N, N, S)
    np.einsum("iis->is", gaps)[:] = np.inf
    if np.any(gaps.min(axis=2) < np.minimum(min_separation, gaps[..., 0]) - 1e-9):
        return False
    for up, down in edges:
        link = gaps[up, down]
        if link.max() > max(transit_range, link[0]) + 1e-9:
            return False
        if longest_gap(paths[up], paths[down]) > max(transit_range, link[0]) + 1e-9:
            return False
    lengths = np.array([path_length(path) for path in paths])
    near = near_misses(samples, samples, lengths, lengths, min_separation)
    for first, second in zip(*np.nonzero(np.triu(near, 1)), strict=True):
        if not spacing_kept(paths[first], paths[second], min_separation):
            return False
    return True


def shortest_ways(distances: SourceDistances, positions: Points2D, start: Points2D) -> tuple[list[Points2D], float]:
    """Each robot's shortest known path from where it stands to its place in ``start`` (a robot
    with none stays), and those paths' lengths summed (the potential a split step lowers)."""
    distance, via = distances.to_all(start)  # (N, N): robot i to robot j's place
    ways = [
        distances.path(i, start[i], int(via[i, i])) if np.isfinite(distance[i, i]) else positions[i][None]
        for i in range(len(start))
    ]
    lengths = np.diag(distance)
    return ways, float(lengths[np.isfinite(lengths)].sum())


def misses_obstacles(roadmap: Roadmap, paths: list[Points2D]) -> bool:
    """Whether every path misses the known obstacles, inflated as the roadmap inflates them (a robot
    that stands inside that inflation, next to a wall, may leave it on its first segment)."""
    for path in paths:
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(path) < 2:
            continue
        first = 0 if bool(roadmap.is_clear(path[:1])[0]) else 1
        if not roadmap.segments_clear(path[first:-1], path[first + 1 :]).all():
            return False
    return True


SAMPLE = 0.25
"""Spacing of the points at which ``guard_clear`` checks a path [map units]."""


def guard_clear(belief: BeliefMap, paths: list[Points2D], robot_radius: float) -> bool:
    """Whether no path comes within ``robot_radius + FOOTPRINT_SLACK`` of a known occupied cell: the
    execution guard's own test (``sim/guard.py``), which halts a robot only for that.

    A walk back retraces, reversed, the part of a path its robot has just driven. When a wall seen
    on the way (often the one that halted the move) only grows the roadmap's inflation over it
    (``radius + clearance``), ``misses_obstacles`` refuses the retrace although the guard would let
    it run and the robot's body passed there a move ago. Then the rewind refused its step and cleared
    its record: the pack was left tethered with nothing to walk back (issue #11, dense 7308 and 8554,
    office 718). The links are checked as before; only the obstacle test is the stage's own."""
    footprint = disc_offsets(robot_radius + FOOTPRINT_SLACK)
    for path in paths:
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        points = [path[:1]]
        for a, b in zip(path[:-1], path[1:], strict=True):
            count = max(int(np.ceil(np.linalg.norm(b - a) / SAMPLE)), 1)
            points.append(a + np.linspace(0.0, 1.0, count + 1)[1:, None] * (b - a))
        rows, cols = cells_of((np.vstack(points)[:, None, :] + footprint[None]).reshape(-1, 2), belief.cells.shape)
        if (belief.cells[rows, cols] == OCCUPIED).any():
            return False
    return True


def stretched(positions: Points2D, targets: Points2D, edges: np.ndarray, transit_range: float) -> bool:
    """Whether a link of ``edges`` ends longer than ``transit_range`` and than it is at ``positions``.

    A timed walk back ends where a recorded move started, on that move's tree. The tree was planned
    for the move's targets; at its start a link of it may have been a pair gap past the transit
    range (the stage admitted it, ``sim/guard.move_transit_range``, since the move did not stretch
    it; the pack may have been joined by other pairs). Walking back would stretch that link to it,
    and the plan's link range (``Placement.package_move``) would raise the stage's bound with it:
    the tracking margin under R_c would be spent (issue #11, test_rewind seed 160227)."""
    up, down = np.asarray(edges, dtype=np.int64).reshape(-1, 2).T
    now = np.linalg.norm(positions[up] - positions[down], axis=1)
    then = np.linalg.norm(targets[up] - targets[down], axis=1)
    return bool(np.any(then > np.maximum(transit_range, now) + 1e-9))
