"""Small map files the tests write themselves (no third-party maps are committed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.maps import FREE, OCCUPIED, UNKNOWN


def office_cells(width: int = 200, height: int = 160, margin: int = 4) -> np.ndarray:
    """``(H, W)`` states (row = y): an office of two room rows off a corridor, unknown outside.

    Walls are 2 pixels thick, doors 16 wide; every room opens onto the corridor.
    """
    cells = np.full((height, width), UNKNOWN, np.uint8)
    x0, y0, x1, y1 = margin, margin, width - margin, height - margin
    cells[y0:y1, x0:x1] = OCCUPIED
    cells[y0 + 2 : y1 - 2, x0 + 2 : x1 - 2] = FREE
    mid = (y0 + y1) // 2
    for wall_y in (mid - 14, mid + 12):  # corridor walls, corridor 24 wide
        cells[wall_y : wall_y + 2, x0:x1] = OCCUPIED
    rooms = np.linspace(x0, x1, 5).astype(int)
    for left, right in zip(rooms[:-1], rooms[1:], strict=True):
        if right < x1:  # wall between neighbouring rooms
            cells[y0 : mid - 12, right - 1 : right + 1] = OCCUPIED
            cells[mid + 14 : y1, right - 1 : right + 1] = OCCUPIED
        door = (left + right) // 2 - 8
        cells[mid - 14 : mid - 12, door : door + 16] = FREE
        cells[mid + 12 : mid + 14, door : door + 16] = FREE
    return cells


def asymmetric_cells() -> np.ndarray:
    """``(H, W)`` = (30, 40) states (row = y): free, walled, with one 4x3 block near the top-left."""
    cells = np.full((30, 40), FREE, np.uint8)
    cells[[0, -1], :] = OCCUPIED
    cells[:, [0, -1]] = OCCUPIED
    cells[24:27, 5:9] = OCCUPIED  # rows 24..26 from the bottom = image rows 3..5 from the top
    return cells


def write_pgm(path: Path, pixels: np.ndarray, magic: bytes = b"P5") -> Path:
    """Write ``(H, W)`` uint8 ``pixels`` (image rows, top first) as a binary PGM."""
    height, width = pixels.shape
    path.write_bytes(magic + f"\n{width} {height}\n255\n".encode() + np.ascontiguousarray(pixels, np.uint8).tobytes())
    return path


def write_yaml(path: Path, image: str, **keys: object) -> Path:
    """A map_server YAML naming ``image``; ``keys`` add or override entries (None drops one)."""
    entries: dict[str, object] = {"image": image, "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
                                  "occupied_thresh": 0.65, "free_thresh": 0.196, **keys}  # fmt: skip
    text = "".join(f"{key}: {value}\n" for key, value in entries.items() if value is not None)
    path.write_text(text)
    return path
