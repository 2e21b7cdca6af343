"""Reading map images safely, and bare PGM/PNG maps.

Only PGM/PPM (P2, P3, P5, P6) and PNG are accepted. The size is read from the
header and checked against :data:`~sim.maps.raster.MAX_PIXELS` before any pixel is
decoded, so an absurd header cannot exhaust memory; a truncated or corrupt file
is one :class:`~sim.maps.raster.MapError` line, never a Pillow traceback.

A bare image has no unknown pixels: a pixel is an obstacle when its darkness
``(255 - value) / 255`` exceeds ``[map] threshold`` (default 0.5), free otherwise.
(For a ``map_saver`` PGM, load its YAML, which marks the 205-grey pixels unknown.)
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from core.types import Grid
from sim.config import WorldConfig
from sim.maps.raster import (
    FREE,
    MAX_PIXELS,
    OCCUPIED,
    MapError,
    MapFrame,
    OccupancyRaster,
    check_size,
    missing_or_special,
)  # fmt: skip

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

FORMATS = ("PNG", "PPM")
"""Pillow format names accepted (Pillow's PPM plugin reads PGM too)."""


def read_pixels(path: Path, source: str) -> tuple[np.ndarray, np.ndarray | None]:
    """The image at ``path``: ``(H, W)`` mean of its colour channels (0-255), and its ``(H, W)`` alpha or None.

    Row 0 is the image's top row, as in the file.

    Raises:
        MapError: a missing, unreadable, corrupt, unsupported or oversized image.
    """
    if not path.is_file():
        raise MapError(f"{source}: {missing_or_special(path)}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path, formats=FORMATS) as image:
                check_size(image.width, image.height, source)
                image.load()
                return _channels(image, source)
    except MapError:
        raise
    except UnidentifiedImageError:
        with path.open("rb") as file:
            head = file.read(8)
        if head.startswith(PNG_MAGIC) or (len(head) > 1 and head[:1] == b"P" and head[1:2] in b"123456"):
            reason = f"its {head[:2]!r}... header cannot be parsed"
            raise MapError(f"{source}: corrupt or unreadable image ({reason})") from None
        raise MapError(
            f"{source}: not a PGM or PNG image (starts with {head!r}); expected magic P2/P5 or \\x89PNG"
        ) from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as error:
        count = re.search(r"\((\d+) pixels\)", str(error))
        size = f"{count.group(1)} pixels" if count else "too large"
        raise MapError(f"{source}: image of {size}: at most 8192x8192 = {MAX_PIXELS} pixels are accepted") from None
    except (OSError, SyntaxError, ValueError, EOFError, MemoryError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise MapError(f"{source}: corrupt or unreadable image ({reason})") from None


def _channels(image: Image.Image, source: str) -> tuple[np.ndarray, np.ndarray | None]:
    if image.mode == "P":
        image = image.convert("RGBA" if "transparency" in image.info else "RGB")
    elif image.mode == "1":
        image = image.convert("L")
    if image.mode not in ("L", "LA", "RGB", "RGBA"):
        raise MapError(f"{source}: pixel mode {image.mode}: expected 8-bit grey or colour (L, LA, RGB, RGBA)")
    pixels = np.asarray(image)
    if pixels.ndim == 2:
        return pixels, None
    if image.mode in ("LA", "RGBA"):
        return pixels[..., :-1].mean(axis=2, dtype=np.float32), pixels[..., -1]
    return pixels.mean(axis=2, dtype=np.float32), None


def load_image(path: Path, config: WorldConfig, source: str | None = None) -> OccupancyRaster:
    """A bare PGM/PNG map: darker than ``config.threshold`` is an obstacle; one pixel is one file unit."""
    source = source or str(path)
    grey, _alpha = read_pixels(path, source)
    return OccupancyRaster(threshold_cells(grey, config.threshold), MapFrame(), source)


def threshold_cells(grey: np.ndarray, threshold: float) -> Grid:
    """``(H, W)`` states, row = y, from ``(H, W)`` grey values with image row 0 at the top."""
    darkness = (255.0 - grey) / 255.0
    return np.where(darkness > threshold, OCCUPIED, FREE).astype(np.uint8)[::-1].copy()
