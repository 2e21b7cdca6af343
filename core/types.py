"""Array shape aliases and small value types shared by every package.

Shapes follow one convention: ``(2,)`` is a point ``(x, y)``, ``(N, 2)`` a list of
points or a polyline, ``(H, W)`` a grid with row = y and column = x. One map unit
is one grid cell; cell ``(row, col)`` covers ``[col, col + 1) x [row, row + 1)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt

Point2D = Annotated[npt.NDArray[np.float64], Literal[2]]
"""One point ``(x, y)`` [map units]."""

Points2D = Annotated[npt.NDArray[np.float64], Literal["N", 2]]
"""``(N, 2)`` points or a polyline [map units]."""

Grid = Annotated[npt.NDArray[np.uint8], Literal["H", "W"]]
"""``(H, W)`` grid of cell states, row = y, column = x."""

Mask = Annotated[npt.NDArray[np.bool_], Literal["H", "W"]]
"""``(H, W)`` boolean grid, row = y, column = x."""

Edges = Annotated[npt.NDArray[np.int64], Literal["E", 2]]
"""``(E, 2)`` robot index pairs; in a tree, ``(parent, child)``."""


@dataclass(frozen=True)
class Scan:
    """One lidar sweep of one or more robots.

    Attributes:
        origins: ``(R, 2)`` ray start points, the sensing robots' centres [map units].
        endpoints: ``(R, 2)`` where each ray ended: the first obstacle hit, or the
            end of its range when ``hits`` is False [map units].
        hits: ``(R,)`` True where the ray stopped on an obstacle.
    """

    origins: Points2D
    endpoints: Points2D
    hits: npt.NDArray[np.bool_]

    @property
    def ranges(self) -> npt.NDArray[np.float64]:
        """``(R,)`` length of each ray [map units]."""
        return np.linalg.norm(self.endpoints - self.origins, axis=1)
