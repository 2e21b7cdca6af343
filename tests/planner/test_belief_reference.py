"""``BeliefMap.apply_scan`` against the straightforward rasteriser it replaced, cell for cell."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.grid import cells_of
from core.types import Scan
from planner.belief import FREE, HIT_NUDGE, OCCUPIED, RAY_SAMPLE_STEP, UNKNOWN, BeliefMap, _UnknownBlocks


def reference_apply_scan(cells: np.ndarray, scan: Scan) -> int:
    """The original (R, S, 2) implementation, kept as the definition of the update."""
    before = int(np.count_nonzero(cells == UNKNOWN))
    shape = cells.shape
    delta = scan.endpoints - scan.origins
    lengths = np.linalg.norm(delta, axis=1)
    samples = int(np.ceil(lengths.max(initial=0.0) / RAY_SAMPLE_STEP)) + 1
    distance = np.arange(samples) * RAY_SAMPLE_STEP
    safe = np.where(lengths > 0, lengths, 1.0)
    fraction = distance[None, :] / safe[:, None]
    limit = np.where(scan.hits, 1.0 - 1e-9, 1.0)
    inside = fraction < limit[:, None]
    points = scan.origins[:, None, :] + fraction[..., None] * delta[:, None, :]
    rows, cols = cells_of(points[inside], shape)
    cells[rows, cols] = np.where(cells[rows, cols] == OCCUPIED, OCCUPIED, 1)
    misses = ~scan.hits
    rows_end, cols_end = cells_of(scan.endpoints[misses], shape)
    cells[rows_end, cols_end] = np.where(cells[rows_end, cols_end] == OCCUPIED, OCCUPIED, 1)
    if scan.hits.any():
        direction = delta[scan.hits] / safe[scan.hits, None]
        nudged = scan.endpoints[scan.hits] + HIT_NUDGE * direction
        on_map = (nudged[:, 0] >= 0) & (nudged[:, 0] < shape[1]) & (nudged[:, 1] >= 0) & (nudged[:, 1] < shape[0])
        hit_rows, hit_cols = cells_of(nudged[on_map], shape)
        cells[hit_rows, hit_cols] = OCCUPIED
    return before - int(np.count_nonzero(cells == UNKNOWN))


coordinate = st.floats(-3.0, 43.0, allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(
    st.lists(
        st.lists(st.tuples(coordinate, coordinate, coordinate, coordinate, st.booleans()), min_size=1, max_size=40),
        min_size=1, max_size=3,
    ),
    st.sampled_from([(40, 40), (25, 40), (40, 17)]),
)  # fmt: skip
def test_apply_scan_matches_the_reference_rasteriser(sweeps, shape):
    """A sequence of scans (rays anywhere, also off the map and of zero length) leaves
    the same cells and reports the same counts as the reference."""
    height, width = shape
    belief = BeliefMap.empty(width, height)
    cells = belief.cells.copy()
    for rays in sweeps:
        values = np.asarray([ray[:4] for ray in rays], dtype=float)
        scan = Scan(values[:, :2], values[:, 2:], np.array([ray[4] for ray in rays]))
        assert belief.apply_scan(scan) == reference_apply_scan(cells, scan)
        assert np.array_equal(belief.cells, cells)
        # The unknown-cell counts that let a scan skip rays stay exact.
        blocks, recount = belief._unknown_blocks(), _UnknownBlocks.count(belief.cells)
        assert np.array_equal(blocks.counts, recount.counts)
        assert np.array_equal(blocks._table(), recount._table())
        assert np.array_equal(blocks.pairs, recount.pairs)


def test_a_direct_write_announced_by_cells_changed_is_seen_by_the_next_scan():
    belief = BeliefMap.empty(30, 30)
    ray = Scan(np.array([[5.5, 5.5]]), np.array([[25.5, 5.5]]), np.array([False]))
    belief.apply_scan(ray)
    belief.cells[5, :] = UNKNOWN
    belief.cells_changed()
    assert belief.apply_scan(ray) == 21


def test_apply_scan_matches_the_reference_on_a_lidar_sweep():
    rng = np.random.default_rng(3)
    belief = BeliefMap.empty(64, 48)
    cells = belief.cells.copy()
    for _ in range(20):
        origins = np.repeat(rng.uniform(0, 64, size=(5, 2)) * [1, 0.75], 126, axis=0)
        angles = np.tile(np.arange(126) * 2 * np.pi / 126, 5)
        reach = rng.uniform(0.0, 20.0, len(origins))
        endpoints = origins + reach[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        scan = Scan(origins, endpoints, reach < 15.0)
        assert belief.apply_scan(scan) == reference_apply_scan(cells, scan)
        assert np.array_equal(belief.cells, cells)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([(96, 96), (70, 101)]), st.floats(0.0, 0.9))
def test_apply_scan_matches_the_reference_along_a_walk_over_a_patchy_map(seed, shape, known):
    """A robot walking in small steps over a map already known in patches: most stretches
    of most rays lie in known cells and are skipped, the rest must mark exactly what the
    reference marks (also rays leaving the map, and the unknown counts stay exact)."""
    rng = np.random.default_rng(seed)
    height, width = shape
    belief = BeliefMap.empty(width, height)
    patches = (rng.random((height // 6 + 1, width // 6 + 1)) < known).repeat(6, axis=0).repeat(6, axis=1)
    patches = patches[:height, :width]
    belief.cells[patches] = rng.choice([FREE, OCCUPIED], size=int(patches.sum()), p=[0.9, 0.1])
    belief.cells_changed()
    cells = belief.cells.copy()
    position = rng.uniform(0, [width, height])
    angles = np.arange(126) * 2 * np.pi / 126
    for _ in range(12):
        position = np.clip(position + rng.normal(0, 1.5, 2), -2.0, [width + 2.0, height + 2.0])
        reach = np.where(rng.random(126) < 0.4, rng.uniform(0.0, 20.0, 126), 20.0)
        origins = np.repeat(position[None], 126, axis=0)
        endpoints = origins + reach[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        scan = Scan(origins, endpoints, reach < 20.0)
        assert belief.apply_scan(scan) == reference_apply_scan(cells, scan)
        assert np.array_equal(belief.cells, cells)
    blocks, recount = belief._unknown_blocks(), _UnknownBlocks.count(belief.cells)
    assert np.array_equal(blocks.pairs, recount.pairs) and np.array_equal(blocks.counts, recount.counts)
