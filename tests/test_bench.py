"""The benchmarks still run against the current interfaces (timings are theirs, not the tests')."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bench", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)  # fmt: skip


def test_bench_planner_wraps_the_plan_seam() -> None:
    # The wrapper must take what the loop passes to plan() (the external nodes too).
    done = _bench("planner", "--counts", "2", "--iterations", "3")
    assert done.returncode == 0, done.stderr
    assert "median" in done.stdout


def test_bench_replan_replays_the_recorded_calls() -> None:
    done = _bench("replan", "--counts", "2", "--iterations", "3", "--repeats", "2")
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1].split()[0] == "2" and done.stdout.splitlines()[-1].split()[-1] == "3"
