"""Reading recordings back in tests, with ``rerun.chunk.RrdReader``."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import rerun.chunk as rc

RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def entity_rows(path: Path, entity: str) -> list[dict]:
    """Every logged row of ``entity`` as a dict of column -> value."""
    rows: list[dict] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a file cut short by an interrupt has no footer
        reader = rc.RrdReader(path)
        for chunk in reader.stream():
            if chunk.entity_path == entity:
                batch = chunk.to_record_batch()
                # log_time is a wall clock in nanoseconds; pyarrow cannot make it a datetime.
                keep = [name for name in batch.schema.names if name != "log_time"]
                rows.extend(batch.select(keep).to_pylist())
    return rows


def robot_positions(path: Path) -> dict[int, np.ndarray]:
    """physics_step -> ``(N, 2)`` logged robot positions."""
    return {row["physics_step"]: np.asarray(row["Points2D:positions"]) for row in entity_rows(path, "/world/robots")}


def rrd(*args: str) -> subprocess.CompletedProcess[str]:
    """Run ``rerun rrd ARGS``."""
    return subprocess.run([RERUN, "rrd", *args], capture_output=True, text=True, timeout=300)
