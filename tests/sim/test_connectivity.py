"""The dense Prim bottleneck against scipy's minimum spanning tree, on random packs."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import pdist

from core.comm import DiscModel
from sim.connectivity import COINCIDENT, BottleneckTracker, bottleneck_edge, pair_distances


def scipy_bottleneck(positions: np.ndarray) -> float:
    """The largest edge of scipy's minimum spanning tree (the implementation Prim replaced)."""
    count = len(positions)
    distances = np.maximum(pdist(positions), COINCIDENT)
    graph = csr_matrix((distances, np.triu_indices(count, k=1)), shape=(count, count))
    return float(minimum_spanning_tree(graph).data.max())


packs = st.integers(2, 16).flatmap(
    lambda count: arrays(np.float64, (count, 2), elements=st.floats(0, 100, allow_nan=False))
)


@settings(max_examples=200, deadline=None)
@given(packs)
def test_bottleneck_equals_scipy_minimum_spanning_tree(positions):
    """Equal to the float, also with coincident robots and ties (drawn coordinates repeat)."""
    assert bottleneck_edge(positions) == scipy_bottleneck(positions)
    assert bottleneck_edge(positions, pdist(positions)) == scipy_bottleneck(positions)


@settings(max_examples=50, deadline=None)
@given(packs, st.floats(1e-9, 150))
def test_the_pack_is_connected_under_exactly_the_ranges_above_the_bottleneck(positions, comm_range):
    """The bottleneck is the smallest range that connects the pack (checked with the links)."""
    edges = DiscModel(comm_range).links(positions)
    parent = list(range(len(positions)))

    def root(node: int) -> int:
        while parent[node] != node:
            node = parent[node]
        return node

    for first, second in edges.tolist():
        parent[root(first)] = root(second)
    connected = len({root(node) for node in range(len(positions))}) == 1
    assert connected == (bottleneck_edge(positions) <= comm_range or bottleneck_edge(positions) == COINCIDENT)


def test_one_robot_has_no_bottleneck():
    assert bottleneck_edge(np.array([[3.0, 4.0]])) == 0.0


@settings(max_examples=100, deadline=None)
@given(packs)
def test_pair_distances_equal_pdist_to_the_bit(positions):
    assert np.array_equal(pair_distances(positions), pdist(positions))


@settings(max_examples=60, deadline=None)
@given(packs, st.integers(0, 2**32 - 1), st.floats(0.01, 5.0))
def test_the_tracker_equals_scipy_at_every_step_of_a_random_walk(start, seed, step):
    """Reusing the last tree never changes the answer, whether or not the tree changes."""
    tracker = BottleneckTracker()
    rng = np.random.default_rng(seed)
    positions = start.copy()
    for _ in range(25):
        assert tracker(positions) == scipy_bottleneck(positions)
        positions = positions + rng.uniform(-step, step, size=positions.shape)
        if rng.random() < 0.1:  # now and then two robots meet exactly
            positions[0] = positions[-1]


walks = st.integers(2, 14).flatmap(
    lambda count: arrays(np.float64, (8, count, 2), elements=st.floats(-3, 3, allow_nan=False))
)


@settings(max_examples=50, deadline=None)
@given(walks, st.floats(5, 60))
def test_the_monitor_on_the_disc_gives_the_old_margin_float_for_float(steps, comm_range):
    """``ConnectivityMonitor(DiscModel(R_c))`` reports ``R_c - bottleneck`` exactly as before the
    seam, step by step along a drifting pack, and counts the same violations."""
    from sim.monitor import ConnectivityMonitor

    start = np.random.default_rng(len(steps[0])).uniform(0, 60, (len(steps[0]), 2))
    monitor = ConnectivityMonitor(DiscModel(comm_range))
    violations = 0
    for drift in np.cumsum(steps, axis=0):
        positions = start + drift
        expected = comm_range - bottleneck_edge(positions)
        assert monitor.observe(positions, pair_distances(positions)) == expected
        violations += expected < 0
    assert monitor.violations == violations and monitor.steps == len(steps)
