"""The benchmarks still run against the current interfaces (timings are theirs, not the tests')."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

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


@pytest.mark.parametrize(("args", "needle"), [
    (("soak", "--count", "0"), "python -m bench soak: error: --count 0"),
    (("soak", "--count", "x"), "python -m bench soak: argument --count: invalid int value: 'x'"),
    (("soak", "--set", "sweep=1"), "python -m bench soak: error: --set: command line: [planner] sweep = 1"),
    (("soak", "--set", "sweep="), "python -m bench soak: error: --set 'sweep=': expected KEY=VALUE"),
    (("verify", "missing.rrd"), "python -m bench verify: error: recording 'missing.rrd': not readable"),
    (("split", "nowhere"), "python -m bench split: error: scenario 'nowhere': no such file"),
    (("swath", "--robots", "0"), "python -m bench swath: error: command line: [pack] count=0"),
    (("scaling", "--sizes", "x"), "python -m bench scaling: error: ValueError: --sizes 'x': expected integers >= 1"),
    (("episode", "--robots", "3"), "python -m bench episode: unrecognized arguments: --robots 3"),
])  # fmt: skip
def test_a_bad_benchmark_argument_is_one_line(args: tuple[str, ...], needle: str) -> None:
    done = _bench(*args)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert needle in done.stderr, done.stderr


def test_the_soak_tells_a_wedged_stall_from_a_slow_one(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(ROOT))  # bench/ is not installed with the package
    from bench.soak import WEDGE_ITERATIONS, flat_tail, table

    assert flat_tail([]) == 0
    assert flat_tail([0.1, 0.2, 0.3]) == 0  # still growing at the end
    assert flat_tail([0.1, 0.5, 0.501, 0.505, 0.509]) == 3  # less than 0.01 since 0.5
    row = {"generator": "maze", "violations": 0, "penetration": False, "to_90": None, "swath_ratio": None}
    wedged = {**row, "termination": "max iterations", "flat_tail": WEDGE_ITERATIONS}
    slow = {**row, "termination": "max iterations", "flat_tail": 3}
    done = {**row, "termination": "coverage target reached", "flat_tail": 200, "to_90": 50}
    maze = table([wedged, slow, done]).splitlines()[1].split()
    assert maze[:4] == ["maze", "3", "2", "1"]  # runs, stalls, wedged
    old = {k: v for k, v in slow.items() if k != "flat_tail"}  # a row from before flat_tail
    assert table([old]).splitlines()[1].split()[3] == "-"
