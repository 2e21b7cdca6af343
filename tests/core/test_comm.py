"""The comm-model seam (core/comm.py): the disc against the distance checks it replaced,
and the laws every registered model must keep."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.distance import pdist

from core.comm import COMM_MODELS, CostModel, DiscModel, make_comm_model, pair_distances

coordinates = st.floats(0, 100, allow_nan=False)
packs = st.integers(1, 12).flatmap(lambda count: arrays(np.float64, (count, 2), elements=coordinates))
pairs = st.integers(0, 20).flatmap(lambda count: arrays(np.float64, (2, count, 2), elements=coordinates))
ranges = st.floats(0.5, 150, allow_nan=False)


def old_links(positions: np.ndarray, comm_range: float) -> np.ndarray:
    """``sim.connectivity.links`` before the seam: every pair within ``comm_range``."""
    rows, cols = np.triu_indices(len(positions), k=1)
    linked = pdist(positions) <= comm_range if len(positions) > 1 else np.zeros(0, dtype=bool)
    return np.column_stack([rows[linked], cols[linked]]).astype(np.int64)


@settings(max_examples=200, deadline=None)
@given(pairs, ranges)
def test_the_disc_links_exactly_the_pairs_within_comm_range(points, comm_range):
    first, second = points
    disc = DiscModel(comm_range)
    distance = np.linalg.norm(first - second, axis=-1)
    assert np.array_equal(disc.linked(first, second), distance <= comm_range)
    assert np.array_equal(disc.margins(first, second), comm_range - distance)
    assert np.array_equal(disc.margins(first, second) >= 0, disc.linked(first, second))


@settings(max_examples=200, deadline=None)
@given(packs, ranges)
def test_the_disc_gives_the_old_links_and_the_old_distances_to_the_bit(positions, comm_range):
    disc = DiscModel(comm_range)
    assert np.array_equal(disc.links(positions), old_links(positions, comm_range))
    assert np.array_equal(disc.links(positions, pdist(positions)), old_links(positions, comm_range))
    assert np.array_equal(disc.pair_costs(positions), pdist(positions))
    assert np.array_equal(pair_distances(positions), pdist(positions))
    given_distances = pdist(positions)
    assert disc.pair_costs(positions, given_distances) is given_distances  # the monitor's fast path
    # the disc's own links() (every recorded physics step) against the margin test it replaces
    fast = disc.links(positions, given_distances)
    assert fast.dtype == np.int64 and fast.shape[1:] == (2,)
    assert np.array_equal(fast, CostModel.links(disc, positions, given_distances))


def test_the_disc_links_a_pair_exactly_at_comm_range():
    positions = np.array([[0.0, 0.0], [35.0, 0.0], [0.0, np.nextafter(35.0, 36.0)]])
    distances, disc = pdist(positions), DiscModel(35.0)
    assert disc.links(positions, distances).tolist() == [[0, 1]]  # 35.0 links, one ulp more does not
    assert np.array_equal(disc.links(positions, distances), CostModel.links(disc, positions, distances))


def test_the_disc_refuses_a_range_that_is_not_positive():
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="comm_range"):
            DiscModel(bad)


def test_the_registry_builds_the_disc_and_names_what_it_accepts():
    model = make_comm_model("disc", 35.0)
    assert isinstance(model, DiscModel) and model.comm_range == 35.0
    assert make_comm_model("disc", 35.0, obstacles=None) == model
    with pytest.raises(ValueError, match=r"model='radio': one of disc, line-of-sight, path-loss"):
        make_comm_model("radio", 35.0)


@pytest.mark.parametrize("name", sorted(COMM_MODELS))
@settings(max_examples=100, deadline=None)
@given(positions=packs, comm_range=ranges)
def test_every_model_keeps_the_laws_the_monitor_and_trajopt_rely_on(name, positions, comm_range):
    model = make_comm_model(name, comm_range)
    assert isinstance(model, CostModel) and model.name == name and model.margin_unit
    count = len(positions)
    rows, cols = np.triu_indices(count, k=1)
    costs = model.pair_costs(positions)
    # pair_costs are the costs of the pairs in pdist order, never negative
    assert np.array_equal(costs, model.costs(positions[rows], positions[cols]))
    assert np.all(costs >= 0)
    # linked iff the margin is >= 0, and links() lists exactly the linked pairs
    linked = model.linked(positions[rows], positions[cols])
    assert np.array_equal(linked, model.margins(positions[rows], positions[cols]) >= 0)
    assert np.array_equal(model.links(positions), np.column_stack([rows[linked], cols[linked]]).reshape(-1, 2))
    # no pair further apart than R_c is linked: the distance bound trajopt enforces is necessary
    assert not np.any(linked & (pdist(positions) > comm_range)) if count > 1 else True
    # the margin falls as the cost grows (so a minimum spanning tree of the costs is the best tree)
    ordered = np.sort(costs)
    assert np.all(np.diff(np.asarray(model.margin_of(ordered), dtype=float)) <= 0)
