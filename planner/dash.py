"""The dash: a convoy over explored ground advances to where there is something to see.

Algorithm 3 moves the pack one hop of ``step_radius`` per iteration toward its frontier goal,
and every iteration ends in a scan. Where the route runs through ground the pack has already
explored, those scans see nothing: in a maze late in a run, where the goal (largest V / d)
is often a few hundred map units away, a third of the iterations went to such hops
(README, "Liveness"). The sensing happens only where an iteration ends, so an iteration
that ends where nothing is unknown within sight is wasted.

**Rule.** ``explored_reach`` is the arc length the convoy (``planner/convoy.py``) can advance
before any robot's path passes a point whose visibility gain V reaches ``gain_threshold``
(the same threshold at which the DFS counts a candidate as seeing nothing new). When it is
longer than one hop, the pack advances that far in one convoy move, so it ends where the
first robot's scan sees new cells; otherwise the paper's one-hop chain moves on.
A variant that went on to the chain's next whole hop (``ceil(reach / step_radius)`` hops, where
the chain's first productive scan would be) was measured too: on the soak's first 23 draws
it took 2314 iterations to 90 % in all against 2191 for this rule and 2305 without a dash
(and simulated time grew), though it was better on paper-sparse N 3 (116 against 131).

**How far** (``dash_to``, tenth session). The lidar scans every ``sensing.every`` physics steps on
the way (``sim/tracking.py``), not only where an iteration ends, so a convoy that goes on past the
first point with V >= ``gain_threshold`` still sees what it passes. Stopping there cost the pack a
second iteration on every trip: on soak draws of two robots with short sensors (maze 510², N 2,
R_s 14; office 465², N 2, R_s 10) 10-20 dashes saw 19-45 cells each and each was followed by a chain
hop onto the frontier. With ``dash_to = "goal"`` (the default), when the head's remaining route is
longer than one hop and the convoy can advance all of it in one move, it does: the trip costs one
iteration, along the route the chain would take hop by hop to the same goal. When the convoy would
have to shorten that step (``convoy_move``: the spacing on the samples), a part of the trip saves no
iteration, so the dash stops where a path first sees V as before (``"gain"``, the ninth session's
rule, also kept as an option). Measured on the soak's office 414², map 3759, N 12: a shortened goal
dash (37.5 of a 95 route, against 35.2 for the gain stop) sent the pack into 45 iterations of
chain/gather churn at a doorway, 90 % at 258 against 191; with the fallback it is 191 again.
The ninth session had measured later stops on the code before the scrap rule (helper E: "on to
the goal when within a hop", "the chain's next whole hop"), which lost mazes 7489 and 3326 there;
with the scrap rule and scrap goals the trips are more frequent and shorter, which is why this was
measured again (README, "Liveness").

**Why only the first leg of each follower is sampled.** Robot ``k``'s trail is its path to
robot ``k - 1`` followed by ``trail_{k-1}``; advancing ``s`` it passes its own leg (up to
``gap_k``) and then the first ``s - gap_k`` of ``trail_{k-1}``, which robot ``k - 1`` passes
itself within its own first ``s``. By induction every point any robot passes within ``s`` is
on the head's route within ``s`` or on a follower's leg within ``s``.

**Safety** is the convoy's: every chain link stays within its arc gap along the trails at
every instant, whatever the advance (``convoy_move``'s bound does not depend on the step
length), the spacing is checked on the synchronous samples as for any convoy step, and the
trajectory stage checks the move as it checks every move. The dash changes only how far one
convoy step goes, never what is admissible.

**Progress.** A dash is used only when it advances more than one hop, so the leader's
remaining route shrinks at least as fast as under the chain. With ``"goal"`` the head ends on the
goal, which is then reviewed as after any move (explored, reached, failed); otherwise it stops where
V first reaches the threshold (up to the samples' spacing, R_s / 4).
"""

from __future__ import annotations

import numpy as np

from core.polyline import arc_lengths, path_length
from core.types import Points2D
from planner.convoy import Chain
from planner.gain import VisibilityGain

SAMPLES_PER_RANGE = 4
"""Route samples per sensing range: V is tested every R_s / 4 of arc length."""


def sample_arcs(path: Points2D, spacing: float, limit: float) -> tuple[np.ndarray, Points2D]:
    """Arc positions every ``spacing`` along ``path`` up to ``limit`` (and the end), and their points."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    cumulative = arc_lengths(path)
    end = min(float(cumulative[-1]), limit)
    arcs = np.append(np.arange(0.0, end, spacing), end)
    if len(path) == 1:
        return arcs[:1], path[:1].copy()
    points = np.column_stack([np.interp(arcs, cumulative, path[:, axis]) for axis in (0, 1)])
    return arcs, points


def first_gain(path: Points2D, gain: VisibilityGain, threshold: float, spacing: float, limit: float) -> float:
    """The first sampled arc position along ``path`` (up to ``limit``) where V >= ``threshold``; inf if none."""
    arcs, points = sample_arcs(path, spacing, limit)
    hits = np.flatnonzero(gain(points) >= threshold)
    return float(arcs[hits[0]]) if len(hits) else np.inf


def explored_reach(chain: Chain, gain: VisibilityGain, threshold: float) -> float:
    """How far the whole chain can advance along its trails before a robot passes a point
    where V >= ``threshold`` (module docstring): the head's remaining route at most."""
    spacing = gain.sensing_range / SAMPLES_PER_RANGE
    remaining = path_length(chain.trails[0])
    reach = min(remaining, first_gain(chain.trails[0], gain, threshold, spacing, remaining))
    for trail, gap in zip(chain.trails[1:], chain.gaps[1:], strict=True):
        reach = min(reach, first_gain(trail, gain, threshold, spacing, min(gap, reach)))
    return reach
