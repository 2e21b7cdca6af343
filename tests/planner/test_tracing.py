"""The traced cell outline (``planner.tracing``) against GEOS's union of one box per cell.

The reference is ``shapely.union_all`` of the cells with collinear vertices removed
(``simplify(..., 0)``), compared after ``shapely.normalize`` byte for byte; the traced
outline itself must also be valid, have the advertised orientation, start vertex and
order, and contain no collinear vertex.
"""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from planner.tracing import cell_union

masks = st.integers(1, 12).flatmap(lambda h: st.integers(1, 12).flatmap(lambda w: arrays(bool, (h, w))))


def union_of_cells(mask: np.ndarray) -> shapely.Geometry:
    rows, cols = np.nonzero(mask)
    return shapely.union_all(shapely.box(cols, rows, cols + 1, rows + 1))


def check_traced(mask: np.ndarray) -> None:
    traced = cell_union(mask)
    if not mask.any():
        assert traced.is_empty
        return
    union = union_of_cells(mask)
    assert shapely.is_valid(traced), shapely.is_valid_reason(traced)
    assert shapely.equals(traced, union)
    assert traced.area == mask.sum()
    reference = shapely.normalize(shapely.simplify(union, 0.0))
    assert shapely.to_wkb(shapely.normalize(traced)) == shapely.to_wkb(reference)
    parts = shapely.get_parts(traced)
    # one part per 4-connected component, each exterior counter-clockwise and each hole clockwise
    assert all(shapely.is_ccw(part.exterior) for part in parts)
    assert all(not shapely.is_ccw(hole) for part in parts for hole in part.interiors)
    for ring in [ring for part in parts for ring in [part.exterior, *part.interiors]]:
        coords = np.asarray(ring.coords)[:-1]
        incoming, outgoing = coords - np.roll(coords, 1, axis=0), np.roll(coords, -1, axis=0) - coords
        assert np.all(incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0] != 0)  # no collinear
        assert tuple(coords[0][::-1]) == min(map(tuple, coords[:, ::-1]))  # starts at its least (y, x)


@settings(max_examples=300, deadline=None)
@given(masks)
def test_traced_outline_is_the_union_of_the_cells(mask) -> None:
    check_traced(mask)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 0.95))
def test_traced_outline_on_larger_masks(seed, density) -> None:
    check_traced(np.random.default_rng(seed).random((40, 60)) < density)


def test_diagonal_contacts() -> None:
    # two components touching at a corner: two polygons
    apart = np.array([[1, 0], [0, 1]], dtype=bool)
    assert len(shapely.get_parts(cell_union(apart))) == 2
    check_traced(apart)
    check_traced(apart[::-1])
    # one component around a cell that touches the outside at a corner: a hole touching the exterior
    hook = np.array([[1, 1, 0], [1, 0, 1], [1, 1, 1]], dtype=bool)
    traced = cell_union(hook)
    assert isinstance(traced, shapely.Polygon) and len(traced.interiors) == 1
    check_traced(hook)
    check_traced(hook[::-1, ::-1])
    # a chequerboard: every contact diagonal
    check_traced(np.indices((7, 9)).sum(axis=0) % 2 == 0)


def test_components_in_row_major_order() -> None:
    mask = np.zeros((6, 6), dtype=bool)
    mask[4, 0] = mask[0, 5] = mask[0, 1] = True
    parts = shapely.get_parts(cell_union(mask))
    assert [tuple(np.asarray(part.exterior.coords)[0]) for part in parts] == [(1.0, 0.0), (5.0, 0.0), (0.0, 4.0)]


@settings(max_examples=60, deadline=None)
@given(masks)
def test_the_traced_outline_option_inflates_the_same_cells(mask):
    """``[planner] outline = "traced"``: unsimplified, both outlines inflate the same point set."""
    from planner.outline import inflated_obstacles

    union = inflated_obstacles(mask, 2.5, 0.0, traced=False)
    traced = inflated_obstacles(mask, 2.5, 0.0, traced=True)
    assert abs(union.area - traced.area) <= 1e-9 * max(1.0, union.area)
    assert shapely.symmetric_difference(union, traced).area <= 1e-9 * max(1.0, union.area)
