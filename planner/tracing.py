"""The union of a grid's True cells as polygons, traced from the mask (no polygon union).

Cell ``(row, col)`` is the square ``[col, col + 1] x [row, row + 1]`` (x = column,
y = row). The result is the union of those squares as a point set, the same as
``shapely.union_all`` of one box per cell, but it is a function of the mask alone:

- one Polygon per 4-connected component of True cells, in the order of the
  components' first cell in row-major order (``scipy.ndimage.label``'s order);
- each exterior counter-clockwise and each hole clockwise (the cells on the left),
  holes in the order of their start vertex;
- a ring's vertices are exactly its corners (no collinear vertex) and it starts at
  its least corner by (y, x).

Diagonal-only contacts (a 2 x 2 block with two True cells on one diagonal): the
union's point set is the same either way, but a valid polygon has simple rings.
When the two cells are in the same component, that component's rings pass through
the shared corner keeping the cells joined (the False cell the component encloses
becomes a hole touching its exterior, or another hole, at that point); when they
are in different components, each component's ring turns around its own cell, and
the two Polygons touch at the point. Every ring is then simple and the
MultiPolygon is valid.

A ring is a cycle of corners: each corner's successor is the next corner along its
outgoing direction, found in the corners sorted by line; cycles are ordered by
pointer jumping, so there is no Python loop over vertices.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import numpy.typing as npt
import shapely
from scipy import ndimage

# Directions a boundary leaves or enters a lattice point: east, north, west, south.
_EAST, _NORTH, _WEST, _SOUTH = 0, 1, 2, 3


def cell_union(mask: npt.NDArray[np.bool_]) -> shapely.Geometry:
    """The union of the True cells of ``(H, W)`` ``mask`` as one (Multi)Polygon (see the module)."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return shapely.Polygon()
    # labels of the 4-connected components (the default cross) in the bounding box of the True
    # cells, so that the work scales with the outline
    filled_rows, filled_cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    top, left = int(filled_rows[0]), int(filled_cols[0])
    labels, _ = ndimage.label(mask[top : filled_rows[-1] + 1, left : filled_cols[-1] + 1])
    rows, cols, into, out = _corners(np.pad(labels, 1))
    first, position, size = _cycles(_successors(rows, cols, into, out))
    heads = np.flatnonzero(first == np.arange(len(first)))  # each ring's least corner, ascending
    lengths = size[heads]
    order = np.lexsort((position, first))  # corners ring by ring, each ring from its head on
    x, y = (cols[order] + left).astype(np.float64), (rows[order] + top).astype(np.float64)
    begin = np.cumsum(lengths) - lengths
    following = np.arange(len(x)) + 1
    following[begin + lengths - 1] = begin
    ring_of = np.repeat(np.arange(len(heads)), lengths)
    hole = np.bincount(ring_of, x * y[following] - x[following] * y, minlength=len(heads)) < 0
    # the component on the left of each ring's first edge (east: the cell north-east of the
    # corner, north: north-west, west: south-west, south: south-east)
    step = out[heads]
    component = labels[rows[heads] - (step >= _WEST), cols[heads] - ((step == _NORTH) | (step == _WEST))]
    rank = np.lexsort((np.arange(len(heads)), hole, component))  # by component, exterior first
    closed = lengths[rank] + 1  # each ring closed by repeating its head
    local = np.arange(closed.sum()) - np.repeat(np.cumsum(closed) - closed, closed)
    local[local == np.repeat(lengths[rank], closed)] = 0
    take = np.repeat(begin[rank], closed) + local
    rings = shapely.linearrings(np.stack([x[take], y[take]], axis=1), indices=np.repeat(np.arange(len(rank)), closed))
    polygons = np.asarray(shapely.polygons(rings, indices=component[rank] - 1))
    return cast(shapely.Geometry, polygons[0] if len(polygons) == 1 else shapely.multipolygons(polygons))


def _corners(
    padded: npt.NDArray[np.int32],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Every corner of the outline: lattice row, column, the direction in and the direction out.

    ``padded`` is the component labels with a ring of zeros. Sorted by (row, column, in);
    a saddle is two corners at one point.
    """
    filled = (padded > 0).view(np.uint8)
    # the four cells around lattice point (i, j) as 4 bits: south-west 1, south-east 2,
    # north-west 4, north-east 8 (cell (i, j) is north-east of its lower-left corner)
    code = filled[:-1, :-1] | (filled[:-1, 1:] << 1) | (filled[1:, :-1] << 2) | (filled[1:, 1:] << 3)
    rows, cols = np.nonzero(_IS_CORNER[code])
    here = code[rows, cols]
    into, out = _INTO[here], _OUT[here]
    where = np.flatnonzero(_IS_SADDLE[here])
    if len(where) == 0:
        return rows, cols, into, out
    # A saddle enters twice: going north and south (cells south-west and north-east True) or
    # east and west (south-east and north-west). Joined cells go around the False cells,
    # separate ones around their own cell.
    r, k = rows[where], cols[where]
    main = here[where] == 9
    joined = np.where(main, padded[r, k] == padded[r + 1, k + 1], padded[r, k + 1] == padded[r + 1, k])
    into_one, into_two = np.where(main, _NORTH, _EAST), np.where(main, _SOUTH, _WEST)
    out_one = np.where(main, np.where(joined, _EAST, _WEST), np.where(joined, _SOUTH, _NORTH))
    out_two = np.where(main, np.where(joined, _WEST, _EAST), np.where(joined, _NORTH, _SOUTH))
    into[where], out[where] = into_one, out_one
    rows, cols = np.concatenate([rows, r]), np.concatenate([cols, k])
    into, out = np.concatenate([into, into_two]), np.concatenate([out, out_two])
    order = np.lexsort((into, cols, rows))
    return rows[order], cols[order], into[order], out[order]


def _direction_tables() -> tuple[
    npt.NDArray[np.bool_], npt.NDArray[np.bool_], npt.NDArray[np.intp], npt.NDArray[np.intp]
]:
    """By the 4-bit code of a lattice point: corner?, saddle?, the direction in and out.

    An edge has True on its left: it leaves east when the north-east cell is True and the
    south-east one is not, and so on. A saddle's second corner is made in ``_corners``.
    """
    code = np.arange(16)
    a, b, c, d = (code & 1) > 0, (code & 2) > 0, (code & 4) > 0, (code & 8) > 0
    count = a.astype(int) + b + c + d
    saddle = (code == 9) | (code == 6)
    into = np.select([c & ~a, a & ~b, b & ~d, d & ~c], [_EAST, _NORTH, _WEST, _SOUTH])
    out = np.select([d & ~b, c & ~d, a & ~c, b & ~a], [_EAST, _NORTH, _WEST, _SOUTH])
    return (count == 1) | (count == 3) | saddle, saddle, into, out


_IS_CORNER, _IS_SADDLE, _INTO, _OUT = _direction_tables()


def _successors(
    rows: npt.NDArray[np.intp], cols: npt.NDArray[np.intp], into: npt.NDArray[np.intp], out: npt.NDArray[np.intp]
) -> npt.NDArray[np.intp]:
    """Each corner's next corner along the outline.

    An edge leaving east ends at the next corner point on its row (the corners between are
    straight), so at the next point in (row, column) order; north at the next in (column,
    row) order; west and south at the previous ones. There, the corner entered the same way.
    """
    point_key = rows * (cols.max() + 2) + cols
    points, point_of = np.unique(point_key, return_inverse=True)  # row-major
    point_rows, point_cols = rows[np.searchsorted(point_key, points)], cols[np.searchsorted(point_key, points)]
    by_column = np.lexsort((point_rows, point_cols))
    column_rank = np.empty_like(by_column)
    column_rank[by_column] = np.arange(len(by_column))
    here = point_of
    target = np.select(
        [out == _EAST, out == _WEST, out == _NORTH],
        [here + 1, here - 1, by_column[np.minimum(column_rank[here] + 1, len(points) - 1)]],
        by_column[np.maximum(column_rank[here] - 1, 0)],
    )
    corner_key = point_of * 4 + into  # ascending: corners are sorted by (row, column, in)
    return np.searchsorted(corner_key, target * 4 + out)


def _cycles(
    successor: npt.NDArray[np.intp],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """For a permutation made of cycles: each element's cycle's least element, its steps from
    that element, and its cycle's length, by pointer jumping (log of the longest cycle rounds)."""
    count = len(successor)
    least = np.arange(count)
    jump = successor.copy()
    span = 1
    while span < count:  # after round k, least is the minimum over 2**k elements ahead
        least = np.minimum(least, least[jump])
        jump = jump[jump]
        span *= 2
    # steps to the cycle's last element (the one before its least), by list ranking
    last = successor[...] == least
    remaining = np.where(last, 0, 1)
    jump = np.where(last, np.arange(count), successor)
    span = 1
    while span < count:
        remaining = remaining + remaining[jump]
        jump = jump[jump]
        span *= 2
    size = remaining[least] + 1
    return least, size - 1 - remaining, size
