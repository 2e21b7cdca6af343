"""Visibility and metric gain on hand-built belief maps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.belief import FREE, OCCUPIED, BeliefMap
from planner.gain import MIN_TRAVEL, GainMemory, VisibilityGain, metric_gain

SENSING_RANGE = 20.0


def test_all_unknown_disc_gives_one() -> None:
    belief = BeliefMap.empty(100, 100)
    gain = VisibilityGain(belief, SENSING_RANGE)(np.array([[50.5, 50.5], [40.2, 61.7]]))
    assert gain == pytest.approx([1.0, 1.0], abs=0.02)


def test_fully_known_disc_gives_zero() -> None:
    belief = BeliefMap.empty(100, 100)
    belief.cells[20:81, 20:81] = FREE
    assert VisibilityGain(belief, SENSING_RANGE)(np.array([[50.0, 50.0]]))[0] == 0.0


def test_known_half_disc_gives_half() -> None:
    belief = BeliefMap.empty(100, 100)
    belief.cells[:, :50] = FREE
    assert VisibilityGain(belief, SENSING_RANGE)(np.array([[50.0, 50.5]]))[0] == pytest.approx(0.5, abs=0.03)


def test_wall_hides_what_is_behind_it() -> None:
    belief = BeliefMap.empty(100, 100)
    belief.cells[:, 55] = OCCUPIED  # a wall 5 cells to the right, the whole map tall
    gain = VisibilityGain(belief, SENSING_RANGE)
    hidden = gain(np.array([[50.5, 50.5]]))[0]
    # Everything right of the wall is hidden: the visible part is the disc left of x = 55.
    theta = math.acos(4.5 / SENSING_RANGE)
    segment = SENSING_RANGE**2 * (theta - math.sin(theta) * math.cos(theta))
    expected = 1 - segment / (math.pi * SENSING_RANGE**2) - (2 * SENSING_RANGE * math.sin(theta)) / (
        math.pi * SENSING_RANGE**2
    )
    assert hidden == pytest.approx(expected, abs=0.04)
    assert hidden < gain(np.array([[30.5, 50.5]]))[0]


def test_map_edge_and_outside_points() -> None:
    belief = BeliefMap.empty(100, 100)
    gain = VisibilityGain(belief, SENSING_RANGE)(np.array([[0.5, 50.5], [-3.0, 50.0], [50.0, 100.0]]))
    assert gain[0] == pytest.approx(0.5, abs=0.04)  # half the disc lies off the map
    assert gain[1] == 0.0 and gain[2] == 0.0


def test_metric_gain_handles_zero_and_unreachable() -> None:
    visibility = np.array([0.5, 0.5, 0.5, 0.0])
    distance = np.array([0.0, 10.0, np.inf, 5.0])
    metric = metric_gain(visibility, distance)
    assert metric[0] == pytest.approx(0.5 / MIN_TRAVEL)
    assert metric[1] == pytest.approx(0.05)
    assert metric[2] == 0.0 and metric[3] == 0.0
    assert np.all(np.isfinite(metric))


def _reference_gain(belief: BeliefMap, sensing_range: float, points: np.ndarray) -> np.ndarray:
    """The gain as first written: a running OR along each ray, every point traced afresh."""
    from planner.gain import _ray_cells

    reach = int(math.ceil(sensing_range)) + 1
    pad = reach + 1
    codes = np.where(belief.cells == 0, 1, 0).astype(np.uint8)  # UNKNOWN -> 1
    codes[belief.cells == OCCUPIED] = 2
    padded = np.pad(codes, pad, constant_values=2)
    ray_cells = _ray_cells(sensing_range)
    height, width = belief.cells.shape
    gains = np.zeros(len(points))
    for index, point in enumerate(points):
        if not (0 <= point[0] < width and 0 <= point[1] < height):
            continue
        x, y = np.floor(point).astype(int)
        ray_codes = padded[ray_cells[..., 1] + y + pad, ray_cells[..., 0] + x + pad]
        clear = ~np.logical_or.accumulate(ray_codes == 2, axis=1)
        seen = clear & (ray_codes == 1)
        gains[index] = len({(int(dx), int(dy)) for dx, dy in ray_cells[seen]}) / len(
            {(int(dx), int(dy)) for dx, dy in ray_cells.reshape(-1, 2)}
        )
    return gains


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.4), st.floats(0.0, 0.1))
def test_gain_equals_the_reference_on_speckled_maps(seed: int, free: float, occupied: float) -> None:
    from planner.belief import UNKNOWN

    assert UNKNOWN == 0
    rng = np.random.default_rng(seed)
    belief = BeliefMap.empty(80, 60)
    belief.cells[rng.random(belief.cells.shape) < free] = FREE
    belief.cells[rng.random(belief.cells.shape) < occupied] = OCCUPIED
    gain = VisibilityGain(belief, 12.0)
    points = rng.uniform(-3, 83, size=(20, 2))
    # the same cells asked again, in later calls and twice in one call, come from the memo
    points = np.concatenate([points, points[:5] + 0.01, points[:3]])
    expected = _reference_gain(belief, 12.0, points)
    assert np.array_equal(gain(points[:10]), expected[:10])
    assert np.array_equal(gain(points), expected)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.4), st.floats(0.0, 0.1), st.sampled_from([7.0, 12.0, 12.5]))
def test_remembered_windows_give_fresh_gains(seed: int, free: float, occupied: float, sensing_range: float) -> None:
    """A memory of traced windows, carried over a sequence of changing beliefs (and shared with
    another R_s), gives exactly the gains of a fresh trace on each belief."""
    rng = np.random.default_rng(seed)
    belief = BeliefMap.empty(70, 50)
    belief.cells[rng.random(belief.cells.shape) < free] = FREE
    memory = GainMemory()
    VisibilityGain(belief, 9.0, memory)(rng.uniform(0, 50, size=(30, 2)))  # another R_s, same memory
    points = rng.uniform(-2, 72, size=(40, 2))
    for _ in range(4):
        # a local change, as a scan makes: most windows stay the same, some do not
        x, y = rng.integers(0, 60), rng.integers(0, 40)
        patch = belief.cells[y : y + 10, x : x + 10]
        patch[rng.random(patch.shape) < 0.5] = FREE
        patch[rng.random(patch.shape) < occupied] = OCCUPIED
        points = np.concatenate([points[10:], rng.uniform(-2, 72, size=(10, 2))])
        remembered = VisibilityGain(belief, sensing_range, memory)(points)
        assert remembered.tobytes() == VisibilityGain(belief, sensing_range)(points).tobytes()
    assert np.array_equal(remembered, _reference_gain(belief, sensing_range, points))


def _reference_seen(belief: BeliefMap, sensing_range: float, point: np.ndarray) -> set[tuple[int, int]]:
    """The map cells ``(x, y)`` a scan from ``point`` sees UNKNOWN, ray by ray (as ``_reference_gain``)."""
    from planner.gain import _ray_cells

    height, width = belief.cells.shape
    if not (0 <= point[0] < width and 0 <= point[1] < height):
        return set()
    x, y = np.floor(point).astype(int)
    seen = set()
    for ray in _ray_cells(sensing_range):
        for dx, dy in ray:
            cx, cy = x + int(dx), y + int(dy)
            if not (0 <= cx < width and 0 <= cy < height) or belief.cells[cy, cx] == OCCUPIED:
                break
            if belief.cells[cy, cx] != FREE:
                seen.add((cx, cy))
    return seen


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.4), st.floats(0.0, 0.1))
def test_fresh_gain_counts_only_cells_nobody_placed_sees(seed: int, free: float, occupied: float) -> None:
    from planner.gain import _ray_cells

    rng = np.random.default_rng(seed)
    belief = BeliefMap.empty(80, 60)
    belief.cells[rng.random(belief.cells.shape) < free] = FREE
    belief.cells[rng.random(belief.cells.shape) < occupied] = OCCUPIED
    gain = VisibilityGain(belief, 12.0)
    placed, points = rng.uniform(-3, 83, size=(3, 2)), rng.uniform(-3, 83, size=(12, 2))
    claimed = gain.claimed()
    assert np.array_equal(gain.fresh(points, claimed), gain(points))  # nothing claimed: plain V
    taken: set[tuple[int, int]] = set()
    for point in placed:
        gain.claim(point, claimed)
        taken |= _reference_seen(belief, 12.0, point)
    disc = len({(int(dx), int(dy)) for dx, dy in _ray_cells(12.0).reshape(-1, 2)})
    expected = [len(_reference_seen(belief, 12.0, point) - taken) / disc for point in points]
    assert gain.fresh(points, claimed) == pytest.approx(expected, abs=1e-12)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(1, 5))
def test_added_is_fresh_then_claim_along_each_row(seed: int, rows: int, per_row: int) -> None:
    rng = np.random.default_rng(seed)
    belief = BeliefMap.empty(80, 60)
    belief.cells[rng.random(belief.cells.shape) < 0.3] = FREE
    belief.cells[rng.random(belief.cells.shape) < 0.05] = OCCUPIED
    gain = VisibilityGain(belief, 12.0)
    points = rng.uniform(-10, 90, size=(rows, per_row, 2))  # some off the map: they add nothing
    points[0, -1] = points[0, 0]  # a repeated point adds nothing either
    expected = np.zeros((rows, per_row))
    for row in range(rows):
        claimed = gain.claimed()
        for column, point in enumerate(points[row]):
            expected[row, column] = gain.fresh(point[None], claimed)[0]
            gain.claim(point, claimed)
    assert np.array_equal(gain.added(points), expected)


def test_metric_gain_prices_a_travel_the_move_takes_anyway() -> None:
    visibility = np.array([0.6, 0.3, 0.6])
    distance = np.array([10.0, 30.0, 60.0])
    assert np.array_equal(metric_gain(visibility, distance, 0.0), metric_gain(visibility, distance))
    assert metric_gain(visibility, distance, 40.0) == pytest.approx([0.6 / 40, 0.3 / 40, 0.6 / 60])


def _capsule_distance(start: np.ndarray, end: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Each cell centre's distance to the segment start-end."""
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]]
    centres = np.stack([xs + 0.5, ys + 0.5], axis=-1)
    along = end - start
    t = np.clip(((centres - start) @ along) / max(float(along @ along), 1e-12), 0.0, 1.0)
    return np.linalg.norm(centres - (start + t[..., None] * along), axis=-1)


@settings(max_examples=20, deadline=None)
@given(st.floats(20.0, 80.0), st.floats(20.0, 80.0), st.floats(20.0, 80.0), st.floats(20.0, 80.0))
def test_a_path_claims_the_swath_its_scans_sweep(x0: float, y0: float, x1: float, y1: float) -> None:
    # ``claim_path`` (``swath_gain``): the scans along a path through the unknown see a capsule of
    # radius R_s round it, whatever the path; ``fresh_path`` counts the same cells, once
    belief = BeliefMap.empty(100, 100)
    gain = VisibilityGain(belief, SENSING_RANGE)
    start, end = np.array([x0, y0]), np.array([x1, y1])
    claimed = gain.claimed()
    fresh = gain.fresh_path(np.stack([start, end]), claimed)
    gain.claim_path(np.stack([start, end]), claimed)
    pad = int(math.ceil(SENSING_RANGE)) + 2
    mask = claimed.reshape(100 + 2 * pad, 100 + 2 * pad)[pad:-pad, pad:-pad]
    distance = _capsule_distance(start, end, (100, 100))
    assert mask[distance <= SENSING_RANGE - 3.0].all()  # the scans every R_s / 4 leave no hole inside
    assert not mask[distance > SENSING_RANGE + 1.5].any()
    assert fresh == pytest.approx(gain.disc_share(int(np.count_nonzero(claimed))))
    assert gain.fresh_path(np.stack([start, end]), claimed) == 0.0
    assert gain.fresh_path(np.stack([start, start]), gain.claimed()) == pytest.approx(gain(start[None])[0])


def test_a_path_past_a_wall_claims_nothing_behind_it() -> None:
    # the swath is V's rays, blocked by known obstacles: a wall beside the path hides what is behind it
    belief = BeliefMap.empty(100, 100)
    belief.cells[55:57, :] = OCCUPIED
    gain = VisibilityGain(belief, SENSING_RANGE)
    claimed = gain.claimed()
    gain.claim_path(np.array([[20.5, 45.5], [80.5, 45.5]]), claimed)
    pad = int(math.ceil(SENSING_RANGE)) + 2
    mask = claimed.reshape(100 + 2 * pad, 100 + 2 * pad)[pad:-pad, pad:-pad]
    assert mask[30:55, 20:80].all() and not mask[57:, :].any()
