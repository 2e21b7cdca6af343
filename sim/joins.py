"""Where a ``robot_join`` robot appears: checked when the scenario is read and when it fires.

**At validation** (``check_join_reach``, called by ``sim.validate.check_base``): a join
position must be inside the map and at least ``[pack] radius`` from every obstacle (as
before), clear of the starting robots when it fires at the start, and *reachable by the
radio*: the free pocket it stands in (where a robot centre may be, obstacles grown by the
radius) must come within the longest link of the comm model (``CommModel.comm_range`` at
the largest R_c of the run: ``[comm] range`` or a ``comm_range`` event) of the space the
starting pack can drive to, or of the base's route. Otherwise no motion of the pack could
ever link the newcomer, and the scenario is refused with one line naming the event.

**At fire time** (``join_spot``): where the robots stand then is only known then. Decision:
a position closer than ``min_separation`` (2 radius + clearance, what the trajectory stage
asks of every two robots) to any robot, working or failed (a wreck is still a body), is
*blocked*; the robot then appears at the nearest clear point (searched on rings ``radius /
2`` apart, out to R_c; a moved point also keeps the planner's inflation, radius +
clearance, from every obstacle), and the event log says where and why. A join is never delayed: later events may
name the newcomer by its index. With no clear point within R_c (a pack packed round it)
the run stops with one line naming the event. A newcomer out of range of the network is
not moved: it joins where asked, the event log says how far it is, and its reconnect
window stays open until the reconnect move brings it in (``planner/reconnect.py``).
"""

from __future__ import annotations

import numpy as np
import shapely

from core.comm import make_comm_model
from core.types import Point2D, Points2D
from sim.scenario import Scenario, ScenarioError

RING_ANGLE_STEP = 1.0
"""Arc between neighbouring candidates on a search ring, in robot radii."""


def check_join_reach(
    scenario: Scenario, index: int, width: float, height: float, obstacles: shapely.Geometry | None,
    starts: Points2D, source: str,
) -> None:  # fmt: skip
    """Refuse ``[[events]][index]`` (a ``robot_join``) if the radio can never reach its position."""
    event = scenario.events[index]
    assert event.position is not None
    radius = scenario.pack.radius
    centres: shapely.Geometry = shapely.box(radius, radius, width - radius, height - radius)
    if obstacles is not None and not shapely.is_empty(obstacles):
        centres = shapely.difference(centres, shapely.buffer(obstacles, radius))
    parts = list(shapely.get_parts(centres))
    point = shapely.Point(*event.position)
    own = min(parts, key=lambda part: part.distance(point)) if parts else point
    reachable = [part for part in parts if any(part.distance(shapely.Point(*start)) <= 1e-9 for start in starts)]
    if scenario.base.present:
        route = scenario.base.route + ((scenario.base.route[0],) if scenario.base.loop else ())
        reachable.append(shapely.LineString(route) if len(route) > 1 else shapely.Point(*route[0]))
    if not reachable:
        return
    ranges = [scenario.comm.range] + [e.range for e in scenario.events if e.range is not None]
    comm = scenario.comm
    models = (comm.model, comm.monitored)
    reach = max(make_comm_model(name, r, obstacles, comm.radio).comm_range for r in ranges for name in models)
    gap = float(shapely.distance(own, shapely.union_all(reachable)))
    if gap > reach:
        x, y = event.position
        raise ScenarioError(f"{source}: [[events]][{index}] position = [{x:g}, {y:g}]: its free pocket is "
                            f"{gap:.3g} from wherever the pack or the base can go; expected at most the radio's "
                            f"reach {reach:g} (the largest R_c of the run), or it could never be linked")  # fmt: skip


def join_spot(
    position: Point2D | tuple[float, float], robots: Points2D, obstacles: shapely.Geometry | None, width: float,
    height: float, radius: float, inflation: float, min_separation: float, search: float,
) -> tuple[Point2D, str | None]:  # fmt: skip
    """Where a joining robot appears, and why it is not ``position`` (None: it is).

    Args:
        position: ``(2,)`` where the event asks for it [map units].
        robots: ``(N, 2)`` every robot body now, failed ones included [map units].
        obstacles: the world's obstacles (None: none).
        width: map width [map units]. height: map height [map units].
        radius: robot radius [map units].
        inflation: how far a robot centre keeps from obstacles [map units].
        min_separation: how far it keeps from every robot [map units].
        search: how far from ``position`` a clear point is looked for [map units].

    Raises:
        ValueError: no clear point within ``search`` (the message says so).
    """
    asked = np.asarray(position, dtype=np.float64)
    robots = np.asarray(robots, dtype=np.float64).reshape(-1, 2)
    # the asked position is validated at least ``radius`` from every obstacle; a moved one keeps ``inflation``
    clear = _clear(asked[None], robots, obstacles, width, height, radius, radius, min_separation)
    if clear[0]:
        return asked, None
    why = _blocker(asked, robots, obstacles, radius, min_separation)
    step = radius / 2
    for ring in np.arange(step, search + 1e-9, step):
        count = max(8, int(np.ceil(2 * np.pi * ring / (RING_ANGLE_STEP * radius))))
        theta = np.arange(count) * (2 * np.pi / count)
        points = asked + ring * np.column_stack([np.cos(theta), np.sin(theta)])
        clear = _clear(points, robots, obstacles, width, height, radius, inflation, min_separation)
        if clear.any():
            return points[int(np.argmax(clear))], why
    raise ValueError(f"{why}, and no clear point within {search:g} of it")


def _clear(
    points: Points2D, robots: Points2D, obstacles: shapely.Geometry | None, width: float, height: float,
    radius: float, inflation: float, min_separation: float,
) -> np.ndarray:  # fmt: skip
    """``(M,)`` True where a new robot may appear (module docstring)."""
    inside = (points[:, 0] >= radius) & (points[:, 0] <= width - radius)
    inside &= (points[:, 1] >= radius) & (points[:, 1] <= height - radius)
    if len(robots):
        inside &= np.linalg.norm(points[:, None] - robots[None], axis=2).min(axis=1) >= min_separation
    if obstacles is not None and not shapely.is_empty(obstacles) and inside.any():
        inside &= np.asarray(shapely.distance(obstacles, shapely.points(points)), dtype=np.float64) >= inflation
    return inside


def _blocker(
    position: Points2D, robots: Points2D, obstacles: shapely.Geometry | None, inflation: float, min_separation: float
) -> str:
    """Why ``position`` is not clear, for the event log."""
    if len(robots):
        gaps = np.linalg.norm(robots - position, axis=1)
        nearest = int(np.argmin(gaps))
        if gaps[nearest] < min_separation:
            return f"r{nearest} stands {gaps[nearest]:.3g} from it (closer than {min_separation:g})"
    if obstacles is not None and not shapely.is_empty(obstacles):
        gap = float(shapely.distance(obstacles, shapely.Point(*position)))
        if gap < inflation:
            return f"an obstacle is {gap:.3g} from it (closer than {inflation:g})"
    return "it is outside the map"
