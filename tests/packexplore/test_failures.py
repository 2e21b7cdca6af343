"""What happens when things go wrong: signals, a full disk, two writers, changed parameters.

The README section "What happens when things go wrong" states these behaviours.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from packexplore.cli import main
from packexplore.sweep import read_rows
from sim.outputs import OutputError, OutputLock, replacing
from sim.recording_io import read_recording
from tests.sim.rrd import rrd

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}

TINY = """name = "tiny"
[map]
width = 80
height = 80
obstacles = 3
[run]
max_iterations = 2
"""


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "packexplore.cli", *args]


def _wait_for(path: Path, size: int, process: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        if path.exists() and path.stat().st_size >= size:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} never reached {size} bytes (exit {process.poll()})")


def _lines(stderr: str) -> list[str]:
    return [line for line in stderr.strip().splitlines() if line.strip()]


@pytest.fixture
def tiny(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    return path


# ---- signals ----


@pytest.mark.slow
def test_sigterm_ends_a_run_like_ctrl_c_and_a_second_writer_is_refused(tmp_path):
    out, summary = tmp_path / "run.rrd", tmp_path / "summary.json"
    partial = tmp_path / "run.partial.rrd"
    first = subprocess.Popen(_cli("run", "--out", str(out), "--summary", str(summary), "--quiet"), env=ENV,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        _wait_for(partial, 200_000, first)
        second = subprocess.run(_cli("run", "--out", str(out), "--quiet"), env=ENV, capture_output=True, text=True,
                                timeout=120)  # fmt: skip
        assert second.returncode == 2
        assert f"another packexplore process (pid {first.pid}) is writing it" in second.stderr
        assert len(_lines(second.stderr)) == 1
        first.send_signal(signal.SIGTERM)
        _, stderr = first.communicate(timeout=60)
    finally:
        first.kill()
    assert first.returncode == 143, stderr
    assert "Traceback" not in stderr
    assert _lines(stderr)[-1].startswith("packexplore: interrupted at iteration")
    assert "by SIGTERM" in stderr
    assert rrd("verify", str(out)).returncode == 0  # closed: it has its footer
    assert not partial.exists()
    data = json.loads(summary.read_text(encoding="utf-8"))
    assert data["termination"] == "interrupted"
    assert len(read_recording(out).steps) > 10
    assert not (tmp_path / ".run.rrd.lock").exists()


def _children(pid: int) -> set[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return set()
    return {int(child) for child in text.split()}


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_sigterm_ends_a_sweep_stops_its_workers_and_a_second_sweep_is_refused(tiny, tmp_path):
    out = tmp_path / "results.csv"
    command = _cli("sweep", "--maps", str(tiny), "--planners", "pack", "--robots", "2,3", "--seeds", "0-20",
                   "--max-iterations", "400", "--executor", "local", "--workers", "2", "--quiet", "--out", str(out))
    process = subprocess.Popen(command, cwd=ROOT, env=ENV, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if out.exists() and out.read_text(encoding="utf-8").count("\n") >= 2:  # header + 1 row
                break
            time.sleep(0.05)
        workers = _children(process.pid)
        assert workers, "the pool has no workers"
        second = subprocess.run(command, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2 and "another packexplore process" in second.stderr, second.stderr
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=60)
    finally:
        os.killpg(process.pid, signal.SIGKILL) if process.poll() is None else None
    assert process.returncode == 143, stderr
    assert "interrupted by SIGTERM" in stderr and "Traceback" not in stderr
    deadline = time.monotonic() + 10
    while any(_alive(worker) for worker in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(worker) for worker in workers), "a worker outlived the sweep"
    rows = read_rows(out)
    assert 1 <= len(rows) < 42 and all(row["status"] == "ok" for row in rows)
    assert len({row["key"] for row in rows}) == len(rows)


def _handles_sigterm(pid: int) -> bool:
    """Whether the process has a handler for SIGTERM (``packexplore.cli.main`` installs it first thing)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    return False


@pytest.mark.parametrize(("number", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("delay", [0.0, 0.25])
def test_an_interrupt_during_start_up_is_one_line(tmp_path, number, status, delay):
    # Before main() runs there is only the interpreter's own start-up (tens of ms);
    # the half second of imports and world building comes after the handlers are in.
    process = subprocess.Popen(_cli("run", "--out", str(tmp_path / "r.rrd"), "--quiet"), env=ENV,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 30
    while not _handles_sigterm(process.pid) and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(delay)
    process.send_signal(number)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == status, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    assert 1 <= len(_lines(stderr)) <= 2 and "packexplore: interrupted" in stderr, stderr


# ---- a full disk ----


def _small_tmpfs(path: Path, size: str) -> bool:
    if os.geteuid() != 0:
        return False
    path.mkdir()
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True).returncode == 0  # fmt: skip


def _check_full_disk_run(result: subprocess.CompletedProcess[str], out: Path) -> None:
    assert result.returncode == 1, result.stderr
    lines = _lines(result.stderr)
    assert "Traceback" not in result.stderr
    assert len(lines) <= 2, result.stderr  # ours, and at most one line rerun's writer logs itself
    assert lines[-1].startswith(f"packexplore: error: {out}: recording could not be written")
    assert "it holds every step up to" in lines[-1]
    run = read_recording(out)  # cut back to the last flush: readable
    assert len(run.steps) > 0 and (run.steps == range(len(run.steps))).all()


@pytest.mark.slow
def test_a_full_disk_ends_a_run_in_one_line_and_keeps_the_recording_readable(tmp_path):
    # RLIMIT_FSIZE fails a write past the limit with EFBIG, as a full disk fails it with ENOSPC
    out = tmp_path / "run.rrd"

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))

    result = subprocess.run(_cli("run", "--out", str(out), "--quiet"), env=ENV, capture_output=True, text=True,
                            timeout=300, preexec_fn=limit)  # fmt: skip
    _check_full_disk_run(result, out)


@pytest.mark.slow
def test_a_full_tmpfs_ends_a_run_and_a_sweep_cleanly(tmp_path):
    disk = tmp_path / "disk"
    if not _small_tmpfs(disk, "160k"):
        pytest.skip("mounting a tmpfs needs root")
    try:
        out = disk / "run.rrd"
        result = subprocess.run(_cli("run", "--out", str(out), "--quiet"), env=ENV, capture_output=True, text=True,
                                timeout=300)  # fmt: skip
        _check_full_disk_run(result, out)
        assert "No space left on device" in result.stderr
        out.unlink()
        (tmp_path / "tiny.toml").write_text(TINY, encoding="utf-8")
        filler = disk / "filler"
        filler.write_bytes(b"\0" * (160_000 - 12_000))  # leave room for a few rows
        table = disk / "results.csv"
        sweep = subprocess.run(_cli("sweep", "--maps", str(tmp_path / "tiny.toml"), "--planners", "pack", "--seeds",
                                    "0-30", "--executor", "serial", "--quiet", "--out", str(table)), env=ENV, cwd=ROOT,
                               capture_output=True, text=True, timeout=600)  # fmt: skip
        assert sweep.returncode == 1, sweep.stderr
        assert len(_lines(sweep.stderr)) == 1 and "No space left on device" in sweep.stderr, sweep.stderr
        rows = read_rows(table)  # the finished rows are kept, whole
        assert 1 <= len(rows) < 31 and all(row["status"] == "ok" for row in rows)
        assert f"the {len(rows)} rows before it are kept" in sweep.stderr
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def test_a_row_that_cannot_be_written_stops_the_sweep_and_keeps_the_rows_before(tiny, capsys, monkeypatch):
    import packexplore.results

    calls = {"count": 0}
    real_fsync = os.fsync

    def fsync(descriptor: int) -> None:
        calls["count"] += 1
        if calls["count"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(descriptor)

    monkeypatch.setattr(packexplore.results.os, "fsync", fsync)
    code = main(["sweep", "--maps", "tiny.toml", "--planners", "pack", "--seeds", "0-4", "--executor", "serial",
                 "--quiet", "--out", "r.csv"])  # fmt: skip
    stderr = capsys.readouterr().err
    assert code == 1 and len(_lines(stderr)) == 1, stderr
    assert "could not be written (No space left on device); the 2 rows before it are kept" in stderr
    monkeypatch.setattr(packexplore.results.os, "fsync", real_fsync)
    assert 2 <= len(read_rows(Path("r.csv"))) <= 3  # the third row was written; only its fsync failed
    assert main(["sweep", "--maps", "tiny.toml", "--planners", "pack", "--seeds", "0-4", "--executor", "serial",
                 "--quiet", "--out", "r.csv"]) == 0  # fmt: skip
    keys = [row["key"] for row in read_rows(Path("r.csv"))]
    assert len(keys) == len(set(keys)) == 5


# ---- outputs written whole, by one writer ----


def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("old", encoding="utf-8")
    with pytest.raises(OutputError, match="the previous file is unchanged"), replacing(target) as temporary:
        temporary.write_text("half", encoding="utf-8")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert target.read_text(encoding="utf-8") == "old"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["summary.json"]
    with replacing(target) as temporary:
        temporary.write_text("new", encoding="utf-8")
    assert target.read_text(encoding="utf-8") == "new"
    assert oct(target.stat().st_mode & 0o777) != oct(0o600)  # an ordinary file, not mkstemp's private one


def test_a_lock_refuses_a_second_writer_and_is_released(tmp_path):
    path = tmp_path / "r.csv"
    with OutputLock(path, "--out"):
        with pytest.raises(Exception, match=rf"another packexplore process \(pid {os.getpid()}\)"):
            OutputLock(path, "--out").__enter__()
    assert not (tmp_path / ".r.csv.lock").exists()
    with OutputLock(path, "--out"):
        pass


def test_figures_never_write_the_results_they_read(tiny, tmp_path, capsys):
    assert main(["sweep", "--maps", "tiny.toml", "--planners", "pack", "--executor", "serial", "--quiet",
                 "--out", "r.csv"]) == 0  # fmt: skip
    results = tmp_path / "r.csv"
    with results.open("a", encoding="utf-8") as file:
        file.write("pack|cut,short")  # a last line without its newline
    before = results.read_bytes()
    assert main(["figures", "r.csv", "--out", "figs"]) == 0
    assert results.read_bytes() == before
    assert (tmp_path / "figs" / "fig5.png").read_bytes()[:4] == b"\x89PNG"
    assert not list((tmp_path / "figs").glob(".*"))  # no temporary left behind


def test_a_scenario_name_never_leads_out_of_logs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(TINY.replace('name = "tiny"', 'name = "../../outside"'), encoding="utf-8")
    assert main(["run", "s.toml", "--quiet"]) == 0
    assert [path.parent.name for path in tmp_path.rglob("*.rrd")] == ["logs"]
    assert not list(tmp_path.parent.glob("outside*"))


def test_recording_ids_differ_between_runs_and_repeat_for_the_same_run(tiny, tmp_path, capsys):
    import rerun.chunk as rrc

    def recording_id(*flags: str) -> str:
        out = tmp_path / f"{len(list(tmp_path.glob('*.rrd')))}.rrd"
        assert main(["run", "tiny.toml", "--out", str(out), "--quiet", *flags]) == 0
        (entry,) = rrc.RrdReader(out).recordings()
        return entry.recording_id

    first = recording_id()
    assert recording_id() == first
    assert recording_id("--rc", "36") != first
    assert recording_id("--robots", "4") != first


# ---- sweeps: rows carry their parameters ----


def _sweep(*flags: str) -> int:
    return main(["sweep", "--maps", "tiny.toml", "--planners", "pack", "--seeds", "0-1", "--executor", "serial",
                 "--quiet", "--out", "r.csv", *flags])  # fmt: skip


def test_a_resume_with_other_parameters_is_refused(tiny, capsys):
    assert _sweep("--max-iterations", "2") == 0
    rows = read_rows(Path("r.csv"))
    assert {(row["max_iterations"], row["coverage_target"], row["wall_limit"]) for row in rows} == {(2, 0.9, 0.0)}
    assert all(len(row["scenario_hash"]) == 16 for row in rows)
    capsys.readouterr()
    assert _sweep("--max-iterations", "3") == 2
    assert "rows were run with other parameters than this sweep's" in capsys.readouterr().err
    assert _sweep("--max-iterations", "2", "--coverage-target", "0.5") == 2
    assert "coverage_target 0.9, now 0.5" in capsys.readouterr().err
    assert _sweep("--max-iterations", "2", "--wall-limit", "60") == 2
    tiny.write_text(TINY.replace("obstacles = 3", "obstacles = 4"), encoding="utf-8")  # the map changed
    assert _sweep("--max-iterations", "2") == 2
    assert "scenario_hash" in capsys.readouterr().err
    tiny.write_text(TINY, encoding="utf-8")
    assert _sweep("--max-iterations", "2") == 0
    assert "0 runs" in capsys.readouterr().out and len(read_rows(Path("r.csv"))) == 2


def test_a_bad_key_anywhere_in_the_grid_stops_the_sweep_before_its_first_run(tiny, tmp_path, capsys):
    (tmp_path / "g.toml").write_text('maps = ["tiny.toml"]\nplanners = ["pack", "teleport"]\n', encoding="utf-8")
    assert main(["sweep", "g.toml", "--executor", "serial", "--quiet", "--out", "r.csv"]) == 2
    assert "[run] planner = 'teleport'" in capsys.readouterr().err
    assert not (tmp_path / "r.csv").exists()
