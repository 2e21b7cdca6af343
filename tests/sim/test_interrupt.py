"""The start-up signal handler never raises inside an import (sim/interrupt.py)."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

from sim import interrupt

BODY = """import os, signal, time
os.kill(os.getpid(), signal.{name})
time.sleep(0.05)  # the handler runs here, inside the import
DONE = True
"""


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_an_import_is_raised_once_the_import_is_done(tmp_path: Path, monkeypatch, number):
    # An exception inside a C extension's init is printed with its traceback and becomes an
    # ImportError (numpy's import_array), so the handler must wait until the import returns.
    name = f"_slow_module_{number.name.lower()}"
    (tmp_path / f"{name}.py").write_text(BODY.format(name=number.name), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    alarm = signal.getsignal(signal.SIGALRM)
    previous = interrupt.install()
    try:
        with pytest.raises(KeyboardInterrupt):
            __import__(name)
            time.sleep(2)  # the retry raises here, within a few ms
            pytest.fail("the signal was lost")
        assert sys.modules[name].DONE  # the module's body ran to its end
        assert interrupt.requested() and interrupt.exit_status() == 128 + number
    finally:
        interrupt.restore(previous)
        sys.modules.pop(name, None)
    assert signal.getsignal(signal.SIGALRM) == alarm  # the retry's handler is gone again
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_a_signal_outside_an_import_is_raised_at_once():
    previous = interrupt.install()
    try:
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
            pytest.fail("not raised at once")
    finally:
        interrupt.restore(previous)


FAILING = """import os, signal
os.kill(os.getpid(), signal.SIGTERM)
raise ImportError("numpy._core.multiarray failed to import")  # what a C extension's init makes of it
"""


def test_whatever_error_a_start_up_signal_turns_into_is_the_interrupt(tmp_path: Path):
    import subprocess

    (tmp_path / "_failing_module.py").write_text(FAILING, encoding="utf-8")
    code = ("import sys; from packexplore import cli; "
            "cli._dispatch = lambda argv: __import__('_failing_module'); sys.exit(cli.main([]))")  # fmt: skip
    env = {"PYTHONPATH": f"{tmp_path}:{Path(__file__).resolve().parents[2]}", "OMP_NUM_THREADS": "1"}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 143, result.stderr
    assert result.stderr.strip() == "packexplore: interrupted by SIGTERM"
