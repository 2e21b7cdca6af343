"""The grid convention shared by the world, the belief map and the coverage measure.

One map unit is one grid cell; cell ``(row, col)`` covers ``[col, col + 1) x [row, row + 1)``,
so row = y and column = x. The execution guard's footprint (``FOOTPRINT_SLACK``,
:func:`disc_offsets`) lives here too: the guard (``sim/guard.py``) and the planner's retrace
test (``planner/walkback.guard_clear``) must read the same cells.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.types import Points2D


def cells_of(points: Points2D, shape: tuple[int, int]) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Row and column indices of the cells holding ``points``, clipped to the grid.

    >>> rows, cols = cells_of(np.array([[0.5, 2.9], [9.99, 0.0]]), (4, 10))
    >>> rows.tolist(), cols.tolist()
    ([2, 0], [0, 9])
    """
    height, width = shape
    # np.clip's answer for integers, without its Python wrapper (also for one point's scalars)
    cols = np.minimum(np.maximum(np.floor(points[..., 0]).astype(np.intp), 0), width - 1)
    rows = np.minimum(np.maximum(np.floor(points[..., 1]).astype(np.intp), 0), height - 1)
    return rows, cols


FOOTPRINT_SLACK = 0.5
"""How far beyond its radius a robot's upcoming path is checked against known obstacles [map units]."""


def disc_offsets(radius: float) -> Points2D:
    """``(F, 2)`` offsets sampling a disc of ``radius`` at half-cell spacing."""
    axis = np.arange(-radius, radius + 1e-9, 0.5)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    return grid[np.linalg.norm(grid, axis=1) <= radius]
