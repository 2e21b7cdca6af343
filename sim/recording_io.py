"""Reading a packexplore recording back: the robots' path, the last belief, the coverage.

The counterpart of ``sim/record.py`` (which writes the ``.rrd`` and documents its layout):
``packexplore render`` and the tests read recordings through :func:`read_recording`. A file
cut short by an interrupt or a kill reads up to its last complete message.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun.chunk as rrc

if TYPE_CHECKING:  # pyarrow comes with rerun
    import pyarrow as pa

__all__ = ["RecordedRun", "read_recording"]


@dataclass(frozen=True)
class RecordedRun:
    """What a recording holds, read back for pictures and checks.

    Attributes:
        config_toml: the resolved scenario.
        obstacles: ground-truth outlines, each ``(K, 2)`` [map units].
        steps: ``(S,)`` physics step numbers, in order.
        positions: ``(S, N, 2)`` robot positions at those steps [map units]; NaN for a robot
            before its ``robot_join`` event.
        belief: ``(H, W)`` the last belief map logged (classes as in ``sim.record.ANNOTATIONS``).
        coverage: the last coverage logged, at iteration ``iterations``; None if none was.
    """

    config_toml: str
    obstacles: list[np.ndarray]
    steps: np.ndarray
    positions: np.ndarray
    belief: np.ndarray | None
    coverage: float | None = None
    iterations: int | None = None


def _rows(batch: pa.RecordBatch, names: list[str]) -> list[dict[str, Any]]:
    """The rows of a chunk's record batch, restricted to ``names`` (log_time cannot be converted)."""
    keep = [name for name in names if name in batch.schema.names]
    rows: list[dict[str, Any]] = batch.select(keep).to_pylist()
    return rows


def read_recording(path: Path) -> RecordedRun:
    """Read a ``.rrd`` written by :class:`sim.record.Recorder` (also one cut short by an interrupt)."""
    config, obstacles, belief = "", [], None
    by_step: dict[int, np.ndarray] = {}
    belief_iteration = -1
    coverage: tuple[int, float] | None = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a file cut short has no footer; the stream reads it anyway
            for chunk in rrc.RrdReader(path).stream():
                batch = chunk.to_record_batch()
                entity = chunk.entity_path
                if entity == "/config":
                    config = _rows(batch, ["TextDocument:text"])[0]["TextDocument:text"][0]
                elif entity == "/world/obstacles":
                    strips = _rows(batch, ["LineStrips2D:strips"])[0]["LineStrips2D:strips"]
                    obstacles = [np.asarray(strip) for strip in strips]
                elif entity == "/world/robots":
                    for row in _rows(batch, ["physics_step", "Points2D:positions"]):
                        by_step[row["physics_step"]] = np.asarray(row["Points2D:positions"], dtype=np.float64)
                elif entity == "/metrics/coverage":
                    for row in _rows(batch, ["iteration", "Scalars:scalars"]):
                        if coverage is None or row["iteration"] >= coverage[0]:
                            coverage = (row["iteration"], float(row["Scalars:scalars"][0]))
                elif entity == "/belief/map":
                    for row in _rows(batch, ["iteration", "SegmentationImage:buffer", "SegmentationImage:format"]):
                        if row["iteration"] > belief_iteration:
                            belief_iteration = row["iteration"]
                            shape = row["SegmentationImage:format"][0]
                            buffer = np.asarray(row["SegmentationImage:buffer"][0], dtype=np.uint8)
                            belief = buffer.reshape(shape["height"], shape["width"])
    except (RuntimeError, OSError) as error:  # empty, truncated mid-message, not an .rrd at all
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ValueError(f"cannot be read ({reason})") from None
    if not config:
        raise ValueError("not a packexplore recording (it has no /config entity)")
    steps = np.array(sorted(by_step), dtype=np.int64)
    widest = max((len(by_step[step]) for step in steps), default=0)  # a robot_join adds a robot mid-run
    positions = np.full((len(steps), widest, 2), np.nan)  # NaN: that robot has not joined yet
    for index, step in enumerate(steps.tolist()):
        positions[index, : len(by_step[step])] = by_step[step]
    last = (None, None) if coverage is None else coverage
    return RecordedRun(config, obstacles, steps, positions, belief, coverage=last[1], iterations=last[0])
