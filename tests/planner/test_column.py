"""The column's promises (planner/column.py), on random box worlds the pack knows.

* the column's links (robot to parent, the base included) span the robots and the base;
* every link stays within its path gap, at most the range it was built with, at every
  instant of the move (random instants, not only the knots), with the base on its road;
* every trail ends on the base's road, and its part before the road is clear of the
  inflated known obstacles;
* the samples ``column_positions`` returns keep the spacing (or the distance two robots
  already stand at), and a column it refuses says why.
"""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.polyline import path_length
from planner.column import Column, NoColumn, build_column, column_positions, points_at
from planner.paths import build_roadmap
from tests.planner.worlds import boxes_world, known_belief, random_boxes

RADIUS, CLEARANCE = 2.0, 1.0
SPACING = 2 * RADIUS + CLEARANCE
LINK = 31.5
SIZE = 96


def _road(rng: np.random.Generator, occupied: np.ndarray, legs: int) -> np.ndarray | None:
    """A polyline of ``legs`` legs clear of the true obstacles by the base's radius (1), as
    ``sim.base.check_route`` asks of a base's route."""
    cells = [shapely.box(c, r, c + 1, r + 1) for r, c in np.argwhere(occupied)]
    obstacles = shapely.union_all(cells) if cells else shapely.Polygon()
    points = [rng.uniform(4, SIZE - 4, size=2)]
    for _ in range(200):
        if len(points) > legs:
            break
        point = rng.uniform(4, SIZE - 4, size=2)
        leg = shapely.LineString([points[-1], point])
        if np.linalg.norm(point - points[-1]) > 5 and (shapely.is_empty(obstacles) or leg.distance(obstacles) >= 1):
            points.append(point)
    return np.asarray(points) if len(points) > legs else None


def _pack(rng: np.random.Generator, roadmap, base: np.ndarray, count: int) -> np.ndarray | None:
    """``count`` robots, each within ``LINK`` and in plain sight of the base or an earlier one, spaced."""
    placed: list[np.ndarray] = []
    for _ in range(count):
        for _attempt in range(200):
            anchors = [base, *placed]
            anchor = anchors[rng.integers(len(anchors))]
            point = anchor + rng.uniform(-LINK, LINK, size=2)
            if np.linalg.norm(point - anchor) > LINK or not roadmap.is_clear(point[None])[0]:
                continue
            if placed and np.min(np.linalg.norm(np.asarray(placed) - point, axis=1)) < SPACING:
                continue
            if roadmap.segments_clear(anchor[None], point[None])[0]:
                placed.append(point)
                break
        else:
            return None
    return np.asarray(placed)


def _spans(column: Column) -> bool:
    """True when following the parents from every robot reaches the base (vertex N) without a cycle."""
    count = len(column.parents)
    for robot in range(count):
        seen, vertex = set(), robot
        while vertex != count:
            if vertex in seen or not 0 <= vertex <= count:
                return False
            seen.add(vertex)
            vertex = int(column.parents[vertex])
    return True


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6), st.integers(1, 6), st.integers(0, 8), st.integers(1, 3))
def test_a_column_keeps_every_link_within_its_gap_at_every_instant(seed, count, boxes, legs):
    rng = np.random.default_rng(seed)
    occupied = random_boxes(rng, SIZE, SIZE, boxes, size=30)
    roadmap = build_roadmap(known_belief(occupied), RADIUS + CLEARANCE, RADIUS)
    road = _road(rng, occupied, legs)
    if road is None:
        return
    positions = _pack(rng, roadmap, road[0], count)
    if positions is None:
        return
    column = build_column(positions, road[0], road, roadmap, LINK)
    if isinstance(column, NoColumn):
        assert column.reason
        return
    assert _spans(column)
    assert np.all(column.gaps <= LINK + 1e-6)
    for trail, gap in zip(column.trails, column.gaps, strict=True):
        assert np.allclose(trail[-1], road[-1])  # every trail ends where the road does
        before_road = trail[: len(trail) - len(road) + 1]
        assert path_length(before_road) >= gap - 1e-6
    speed = float(rng.uniform(0.5, 8.0))
    duration = path_length(road) / speed
    instants = np.sort(rng.uniform(0.0, duration, size=200))
    robots = np.stack([points_at(trail, speed * instants) for trail in column.trails], axis=1)  # (S, N, 2)
    vertices = np.concatenate([robots, points_at(road, speed * instants)[:, None]], axis=1)
    edges = column.edges
    links = np.linalg.norm(vertices[:, edges[:, 0]] - vertices[:, edges[:, 1]], axis=2)  # (S, N)
    assert np.all(links <= column.gaps[None] + 1e-6)
    found = column_positions(column, road, speed, np.linspace(0.0, duration, 60), SPACING)
    if isinstance(found, NoColumn):
        assert "closer than" in found.reason
        return
    times, ahead = found
    assert len(times) >= 2 and ahead.shape == (len(times), count, 2)
    gaps = np.linalg.norm(ahead[:, :, None] - ahead[:, None], axis=3)
    gaps[:, np.arange(count), np.arange(count)] = np.inf
    assert np.all(gaps >= np.minimum(SPACING, gaps[0])[None] - 1e-6)


def test_a_robot_behind_a_wall_has_no_column_and_the_reason_names_it():
    occupied = boxes_world(SIZE, SIZE, [(40, 0, 44, 90)])  # a wall with a gap at the top
    roadmap = build_roadmap(known_belief(occupied), RADIUS + CLEARANCE, RADIUS)
    road = np.array([[30.0, 20.0], [30.0, 60.0]])
    positions = np.array([[34.0, 20.0], [55.0, 20.0]])  # r1 is 21 away in a straight line, ~150 by path
    column = build_column(positions, road[0], road, roadmap, LINK)
    assert isinstance(column, NoColumn)
    assert column.reason.startswith("r1 has no known path within 31.5")


def test_a_column_strings_a_chain_on_the_road_and_keeps_its_gaps():
    roadmap = build_roadmap(known_belief(np.zeros((SIZE, SIZE), dtype=bool)), RADIUS + CLEARANCE, RADIUS)
    road = np.array([[20.0, 20.0], [80.0, 20.0], [80.0, 80.0]])
    positions = np.array([[10.0, 20.0], [20.0, 10.0], [0.0 + 5.0, 10.0]])
    column = build_column(positions, road[0], road, roadmap, LINK)
    assert isinstance(column, Column)
    times, ahead = column_positions(column, road, 5.0, np.linspace(0.0, 20.0, 101), SPACING)  # type: ignore[misc]
    base = points_at(road, 5.0 * times)
    assert np.allclose(base[-1], [80.0, 60.0])  # 100 along the road: 60 east, 40 north
    vertices = np.concatenate([ahead, base[:, None]], axis=1)
    links = np.linalg.norm(vertices[:, column.edges[:, 0]] - vertices[:, column.edges[:, 1]], axis=2)
    assert np.allclose(links[0], np.linalg.norm(positions - vertices[0, column.parents], axis=1))
    assert np.all(links <= column.gaps + 1e-9)
    # past the corner every robot is on the road's northern leg, at its gap behind its parent
    assert np.allclose(ahead[-1, :, 0], 80.0)
