"""What the pack planner can be tuned with.

``PlannerConfig`` is read field by field from a scenario's ``[planner]`` table, so
every field is a plain ``int``/``float``/``bool``/``str`` (or ``None``-able). What the
planner knows about the pack, and the lengths derived from both, are in ``planner.spec``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FOLLOW_MODES = ("convoy", "dfs")
OUTLINES = ("union", "traced")
TRAVEL_PRICES = ("path", "move", "rate")
HOP_GAINS = ("robot", "pack")
START_ROBOTS = ("max-gain", "max-degree")
SWATH_GAINS = ("paths", "hop", "off")


def require(condition: bool, name: str, value: object, accepted: str) -> None:
    """Raise the project's one-line ``ValueError`` unless ``condition`` holds (``planner.spec`` too)."""
    if not condition:
        raise ValueError(f"{name}={value!r}: {accepted}")


def finite(value: object) -> bool:
    """Whether ``value`` is a finite int or float (not a bool)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class PlannerConfig:
    """Tuning of the pack planner (Algorithms 1-3 of the paper).

    Attributes:
        angles: how many candidate points are spread evenly on each candidate circle,
            starting at 0 deg (the paper's 0, 30, ..., 330 deg is 12).
        step_radius: radius of the start robot's candidate circle [map units];
            None for R_c, as in the paper.
        margin: safety margin as a fraction of R_c: planned links are at most
            R_c * (1 - margin), so tracking errors do not break the radio link.
        transit_margin: while the pack moves, a link may stretch to
            R_c * (1 - transit_margin) (at most ``margin``); the slack between the
            two lets a detour be timed, and what is left below R_c covers a robot
            that the execution guard stops off its trajectory.
        clearance: extra distance kept from known obstacles and between robots,
            on top of the robot radius [map units].
        gain_threshold: Algorithm 3 (frontier path planning) takes over when the best
            visibility gain of all candidates is below this [fraction of the sensor
            disc, 0..1].
        stall_iterations: K; Algorithm 3 also takes over when coverage (known cells)
            has not grown for this many planning iterations, and a frontier goal
            toward which the leader has not progressed for this many iterations counts
            as one failed attempt [iterations].
        blacklist_after: a frontier goal that failed this many attempts is never
            chosen again (as explore_lite does) [attempts].
        min_frontier_cells: frontier clusters smaller than this are ignored [cells].
        simplify_tolerance: how far the obstacle outlines may be simplified before
            they are inflated; the outline is first grown by the same amount, so the
            simplified obstacle still covers every known occupied cell [map units].
        outline: how the known obstacle cells become polygons before simplification:
            ``"traced"`` (the default since the sixth session; ``planner/tracing.py``: the
            cells' union traced from the mask, a function of the mask alone, so the roadmap
            no longer depends on the order GEOS is handed the boxes, and about twice as fast
            to build) or ``"union"`` (GEOS unions the cells' run boxes: the roadmap of the
            tables published before the sixth session; the same point set, but its vertices
            start elsewhere, so simplification, and with it every path, differs).
        follow: how Algorithm 3 moves the pack toward its frontier goal: ``"convoy"``
            (``planner/convoy.py``: every robot on the leader's trail, one speed) or
            ``"dfs"`` (the paper's: the leader hops, the DFS chains the rest behind it).
        start_robot: Algorithm 1's start robot: ``"max-gain"`` (the paper's: largest
            visibility gain where it stands) or ``"max-degree"`` (most neighbours within
            the link range; ties go to the larger gain).
        resume_gain: after a frontier goal is done, the DFS takes over again only if its
            best candidate sees at least this visibility gain, else the next frontier
            goal is chosen at once (no dfs/frontier flapping on scraps) [fraction of the
            sensor disc, 0..1].
        refuse_futile: issue #11's no-futile-plan rule (``planner/repeats.py``), opt-in: since
            the known cells last grew, never propose a move already made from the same place
            nor a plan that moves nobody; escalate (fail the goal, hand the DFS over) and plan
            again instead. It un-wedges the ``dense-wedge`` and ``office-wedge`` scenarios but
            makes 14 robots on paper-dense slower and ends some office runs early with
            "every reachable frontier failed" (README, "Liveness"), so it is off by default.
        refuse_repeats: the narrower rule of issue #11 (``planner/repeats.py``, "No repeated
            move"), opt-in: since the known cells last grew, a move already made from
            the same place is never proposed again; the pack walks further back along the
            moves that brought it instead, and only when there is nothing left to walk back
            does the goal count one failure (at most one per iteration). Holds are left to
            the K rule. ``refuse_futile`` includes it. Either rule also turns on the convoy's
            merge move (``merge.merge_move``). It lifts office soak draws but makes 14 robots
            on paper-dense slower (README, "Liveness"), so it is off by default.
        union_gain: Algorithm 2 scores a child's candidate by the unknown cells a scan there
            would see that no robot placed before it in the same plan will see (the union of
            new area grows most), not by all it would see (the paper's V).
        travel_price: the distance d of Algorithm 2's metric gain M = V / d: ``"path"`` (the
            paper's: the candidate's shortest-path length) or ``"move"`` (the length, but at
            least the longest path placed so far in the same plan: the pack waits for its
            slowest robot, so a shorter path saves no time) or ``"rate"`` (the plan's gain per
            unit of travel: what the robots placed so far see plus the candidate's V, over that
            distance; a detour makes every robot wait, so it must pay for the whole pack).
        hop_gain: how Algorithm 1's start robot picks its hop on its circle: ``"robot"`` (the
            paper's: the best V of its own disc) or ``"pack"`` (the largest union of unknown
            cells the whole pack would see, every robot moved by the same hop).
        keep_formation: Algorithm 2 also offers each child the spot that keeps its offset from
            its parent (the pack moves as one), besides the circle around the parent.
        rate_switch: Algorithm 3 also takes over when the best (robot, frontier goal) pair
            earns more per unit of travel (V / d) than the DFS's best candidate over its hop
            (V / ``step_radius``): the pack leaves scraps for a large frontier.
        rewind_after: K of issue #11's liveness fallback (``planner/rewind.py``): when the known
            cells have grown by less than ``gain_threshold`` of a sensor disc over this many
            iterations while a frontier goal is reachable, the pack walks its moves back until a
            convoy can form and convoys to the nearest frontier; 0 turns it off (``pack-paper``)
            [iterations].
        tether_guard: the DFS's fallback of staying put (a robot with no admissible candidate)
            is refused when no known path of at most two transit ranges joins the robot to its
            parent's new position: a link through a wall, which no chain, gather or retreat holds
            (issue #11's tether; ``planner/placement.py``).
        exact_spacing: the DFS and the draw-in test a robot's path exactly (point to polyline)
            against every robot that stands within the spacing of it (placed and staying, or
            still to be placed in the draw-in), and a stay against the paths of the placed
            robots within the spacing; the 64 samples can miss the dip that the trajectory
            stage then refuses at once, so it carries nothing out and the same plan comes again
            (issue #11's zero-prefix wedge; ``planner/placement.py``). The fallback's walk back
            then also refuses a step that restores a gap below the one a pair stands at now
            (``planner/rewind.py``; without it the plan asks the stage to keep the recorded gap).
        skip_creeps: opt-in: a plan in which no robot moves ``MIN_STEP`` counts as still: the
            loop calls ``unstick``, which passes over roots whose DFS only creeps
            (``planner/unstick.py``). It lifts soak 11's maze 2171 a little but slows its
            dense 2929 (README, "Liveness"), so it is off by default.
        spare_journeys: an iteration in which the loop's frontier goal gets nearer to the pack
            than ever on the map of now restarts the fallback's flat window
            (``planner/journey.py``; the fallback is off in ``pack-paper``).
        dash: with ``follow = "convoy"``, when no robot's path sees V of ``gain_threshold`` for more
            than one hop ahead (the route runs through explored ground), the pack advances in one
            convoy move to the first point where one would (``planner/dash.py``); the scans on
            the way would see nothing. ``pack-paper`` pins it off (its follow is the paper's).
        scrap_gain: a DFS plan whose moved robots together see less than this where they stop hands
            over to Algorithm 3 (``PackPlanner._scraps``); 0 turns it off (``pack-paper``)
            [fraction of the sensor disc, summed over the moved robots].
        hop_scale: Algorithm 1's start robot hops on a circle of ``hop_scale * step_radius``
            (``Placement.hop_radius``); Algorithm 3's leader still hops ``step_radius``.
            ``pack-paper`` pins it to 1 (the paper's hop of R_c).
        hop_rings: with ``hop_scale`` != 1, the start robot's circle of ``step_radius`` is offered
            too (both rings; the score chooses, ties to the shorter hop). ``pack-paper``: off.
            Why: the hop then scales with how open the ground ahead is. With ``hop_gain = "pack"``
            the far ring wins only where the pack's translated discs (with ``swath_gain``: swaths)
            see more unknown there than on the near ring, i.e. the ground beyond the near ring is open
            and unseen; next to
            obstacles or explored ground the far candidates fail the sight and clearance tests or
            see less, and the pack hops R_c as before (measured: README "Coverage speed").
        dash_to: how far the dash goes: ``"goal"`` (the head's whole remaining route: the scans
            on the way see what it passes, so one trip costs one iteration) or ``"gain"`` (the
            ninth session's: to where a robot's path first reaches ``gain_threshold`` of V, a
            chain hop after it); ``planner/dash.py``.
        scrap_goals: Algorithm 3 passes over frontier goals that see less than ``scrap_gain`` of
            a sensor disc while an allowed reachable goal sees that much (``planner/goal.py``);
            off with ``scrap_gain = 0`` (``pack-paper``) and with external nodes.
        verify_unreachable: before "no reachable frontier" is claimed, the roadmap is rebuilt with
            bevelled corners (``planner.outline.BEVEL``); if a frontier is reachable on it, the run
            plans on the bevel from then on instead of ending (``planner/honest.py``: mitred corners
            close diagonal gaps a round footprint passes). ``pack-paper``: off.
        swath_gain: with ``union_gain``, what Algorithms 1-2 count of what the scans see along each
            path (the swath the sensor sweeps in transit), not only the disc where a robot stops:
            ``"paths"``: a placed robot claims its path's swath, a child's candidate scores its
            path's and the start robot's hop the pack's translated swaths; ``"hop"``: the same but a
            child's candidate is still scored by its stop; ``"off"`` (the default, opt-in: it missed
            the eleventh session's gate, README "Coverage speed"): the stops only.
            ``planner/scoring.py``. ``pack-paper``: off; not with external nodes.
        squeeze: with ``follow = "convoy"``, when neither the convoy, the gather nor the merge moves a
            pack split by paths, a robot of the smallest path group walks a straight segment, known
            free and clear of known obstacles by the guard's footprint and ``SQUEEZE_SLACK``, to a radio
            neighbour outside it (``planner/squeeze.py``: the roadmap's grown outlines close gaps the
            footprint passes). ``pack-paper``: off.
        sweep: opt-in: each DFS iteration (Algorithms 1-2, no external nodes) also evaluates line-abreast
            moves: the pack straight and synchronously to a line perpendicular to a heading, every robot on
            a known-obstacle-clear segment, links and spacing kept throughout (``planner/sweep.py``); one
            replaces the DFS plan when its swath per second of motion is larger. ``pack-paper``: off.

    Why the default scores by the pack's rate and offers the long hop: ``planner/scoring.py``.
    """

    angles: int = 12
    step_radius: float | None = None
    margin: float = 0.1
    transit_margin: float = 0.06
    clearance: float = 1.0
    gain_threshold: float = 0.02
    stall_iterations: int = 5
    blacklist_after: int = 3
    min_frontier_cells: int = 3
    simplify_tolerance: float = 1.0
    outline: str = "traced"
    follow: str = "convoy"
    start_robot: str = "max-gain"
    resume_gain: float = 0.05
    refuse_futile: bool = False
    refuse_repeats: bool = False
    union_gain: bool = True
    travel_price: str = "rate"
    hop_gain: str = "pack"
    keep_formation: bool = True
    rate_switch: bool = False
    rewind_after: int = 15
    tether_guard: bool = False
    exact_spacing: bool = False
    skip_creeps: bool = False
    spare_journeys: bool = True
    dash: bool = True
    scrap_gain: float = 0.2
    hop_scale: float = 2.0
    hop_rings: bool = True
    dash_to: str = "goal"
    scrap_goals: bool = True
    verify_unreachable: bool = True
    swath_gain: str = "off"
    squeeze: bool = True
    sweep: bool = False

    def __post_init__(self) -> None:
        require(isinstance(self.refuse_futile, bool), "refuse_futile", self.refuse_futile, "true or false")
        require(isinstance(self.refuse_repeats, bool), "refuse_repeats", self.refuse_repeats, "true or false")
        require(isinstance(self.tether_guard, bool), "tether_guard", self.tether_guard, "true or false")
        require(isinstance(self.exact_spacing, bool), "exact_spacing", self.exact_spacing, "true or false")
        require(isinstance(self.skip_creeps, bool), "skip_creeps", self.skip_creeps, "true or false")
        require(isinstance(self.spare_journeys, bool), "spare_journeys", self.spare_journeys, "true or false")
        require(isinstance(self.dash, bool), "dash", self.dash, "true or false")
        require(finite(self.scrap_gain) and self.scrap_gain >= 0, "scrap_gain", self.scrap_gain, "a number >= 0")
        require(finite(self.hop_scale) and self.hop_scale > 0, "hop_scale", self.hop_scale, "a number > 0")
        require(isinstance(self.hop_rings, bool), "hop_rings", self.hop_rings, "true or false")
        require(self.swath_gain in SWATH_GAINS, "swath_gain", self.swath_gain, '"paths", "hop" or "off"')
        require(self.dash_to in ("goal", "gain"), "dash_to", self.dash_to, '"goal" or "gain"')
        require(isinstance(self.scrap_goals, bool), "scrap_goals", self.scrap_goals, "true or false")
        require(isinstance(self.squeeze, bool), "squeeze", self.squeeze, "true or false")
        require(isinstance(self.sweep, bool), "sweep", self.sweep, "true or false")
        require(
            isinstance(self.verify_unreachable, bool), "verify_unreachable", self.verify_unreachable, "true or false"
        )
        require(
            isinstance(self.angles, int) and not isinstance(self.angles, bool) and 3 <= self.angles <= 360,
            "angles",
            self.angles,
            "an integer from 3 to 360",
        )
        require(
            self.step_radius is None or (finite(self.step_radius) and self.step_radius > 0),
            "step_radius",
            self.step_radius,
            "a number > 0, or omit it for R_c",
        )
        require(finite(self.margin) and 0 <= self.margin < 1, "margin", self.margin, "a number in [0, 1)")
        require(finite(self.clearance) and self.clearance >= 0, "clearance", self.clearance, "a number >= 0")
        require(
            finite(self.gain_threshold) and 0 <= self.gain_threshold <= 1,
            "gain_threshold",
            self.gain_threshold,
            "a number in [0, 1]",
        )
        require(
            isinstance(self.rewind_after, int) and not isinstance(self.rewind_after, bool) and self.rewind_after >= 0,
            "rewind_after",
            self.rewind_after,
            "an integer >= 0 (0 turns the fallback off)",
        )
        for name in ("stall_iterations", "blacklist_after", "min_frontier_cells"):
            value = getattr(self, name)
            require(
                isinstance(value, int) and not isinstance(value, bool) and value >= 1, name, value, "an integer >= 1"
            )
        require(
            finite(self.transit_margin) and 0 <= self.transit_margin <= self.margin,
            "transit_margin",
            self.transit_margin,
            f"a number in [0, margin = {self.margin}]",
        )
        require(isinstance(self.union_gain, bool), "union_gain", self.union_gain, "true or false")
        require(
            self.travel_price in TRAVEL_PRICES,
            "travel_price",
            self.travel_price,
            f"one of {', '.join(TRAVEL_PRICES)}",
        )
        require(self.hop_gain in HOP_GAINS, "hop_gain", self.hop_gain, f"one of {', '.join(HOP_GAINS)}")
        require(isinstance(self.keep_formation, bool), "keep_formation", self.keep_formation, "true or false")
        require(isinstance(self.rate_switch, bool), "rate_switch", self.rate_switch, "true or false")
        require(self.outline in OUTLINES, "outline", self.outline, f"one of {', '.join(OUTLINES)}")
        require(self.follow in FOLLOW_MODES, "follow", self.follow, f"one of {', '.join(FOLLOW_MODES)}")
        require(self.start_robot in START_ROBOTS, "start_robot", self.start_robot, f"one of {', '.join(START_ROBOTS)}")
        require(
            finite(self.resume_gain) and 0 <= self.resume_gain <= 1,
            "resume_gain",
            self.resume_gain,
            "a number in [0, 1]",
        )
        require(
            finite(self.simplify_tolerance) and 0 <= self.simplify_tolerance <= 2,
            "simplify_tolerance",
            self.simplify_tolerance,
            "a number in [0, 2]",
        )
