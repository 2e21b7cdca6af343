"""The connection graph and the motion check on the comm model: the disc gives what the
hard-coded distance tests gave (planner/graph.py, planner/motion.py)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.distance import pdist, squareform

from core.comm import DiscModel
from planner.graph import connection_graph, is_connected, spanning_tree
from planner.motion import TAU_SAMPLES, motion_admissible

packs = st.integers(1, 10).flatmap(
    lambda count: arrays(np.float64, (count, 2), elements=st.floats(0, 100, allow_nan=False))
)


def old_connection_graph(positions: np.ndarray, comm_range: float) -> np.ndarray:
    """``planner.graph.connection_graph`` before the seam, dense."""
    distances = squareform(pdist(positions))
    linked = (distances <= comm_range) & ~np.eye(len(distances), dtype=bool)
    return np.where(linked, np.maximum(distances, 1e-12), 0.0)


@settings(max_examples=150, deadline=None)
@given(packs, st.floats(1, 120), st.floats(0.5, 1.0))
def test_the_disc_graph_is_the_old_distance_graph_at_r_c_and_at_the_link_range(positions, comm_range, fraction):
    disc = DiscModel(comm_range)
    link_range = comm_range * fraction
    assert np.array_equal(connection_graph(positions, disc).toarray(), old_connection_graph(positions, comm_range))
    assert np.array_equal(
        connection_graph(positions, disc, link_range).toarray(), old_connection_graph(positions, link_range)
    )
    assert is_connected(positions, disc) == (_components(positions, comm_range) == 1)
    order, parent = spanning_tree(positions, 0, link_range, disc)
    assert sorted(order.tolist()) == list(range(len(positions))) and parent[0] == -1


def _components(positions: np.ndarray, comm_range: float) -> int:
    from scipy.sparse.csgraph import connected_components

    return int(connected_components(old_connection_graph(positions, comm_range) > 0, directed=False)[0])


motions = arrays(np.float64, (3, TAU_SAMPLES, 2), elements=st.floats(0, 40, allow_nan=False))


@settings(max_examples=200, deadline=None)
@given(motions, st.floats(20, 40), st.floats(0.5, 0.99), st.floats(0, 5))
def test_asking_the_disc_changes_no_admission_below_r_c(samples, comm_range, fraction, separation):
    """With the transit range below R_c, the disc's own check holds wherever the distance bound does."""
    motion, parent, other = samples
    transit_range = comm_range * fraction
    plain = motion_admissible(motion, parent, [parent, other], transit_range, separation)
    assert motion_admissible(motion, parent, [parent, other], transit_range, separation, DiscModel(comm_range)) == plain


def test_a_link_the_model_drops_in_transit_is_not_admitted():
    """A bound above R_c (as no run uses) shows that the model itself is asked."""
    parent = np.zeros((TAU_SAMPLES, 2))
    motion = np.column_stack([np.linspace(10.0, 30.0, TAU_SAMPLES), np.zeros(TAU_SAMPLES)])
    assert motion_admissible(motion, parent, [], 40.0, 0.0)
    assert not motion_admissible(motion, parent, [], 40.0, 0.0, DiscModel(25.0))
    # a link that starts broken is left to the distance bound
    assert motion_admissible(motion[::-1], parent, [], 40.0, 0.0, DiscModel(25.0))
