"""Ctrl-C and SIGTERM that survive native code, and end a run cleanly.

A ``KeyboardInterrupt`` raised inside native code is lost: ipopt (through CasADi)
catches it and reports a failed solve, and pymunk's cffi callbacks print it with a
traceback and carry on. So while an episode or a sweep runs (inside :func:`deferred`)
the handler installed here only records the signal; the episode loop asks
:func:`requested` at every physics step and after every solve and raises
``KeyboardInterrupt`` itself, in Python. Outside :func:`deferred` (start-up: imports,
parsing, building the world) the handler raises ``KeyboardInterrupt`` at once, so
``check`` or a slow start-up stop at the first signal; but not inside an import: an
exception inside a C extension's module init is printed with its traceback and turned
into an ``ImportError`` (numpy's ``import_array``, under shapely), so while an import is
on the stack the handler only records the signal and looks again every 5 ms (SIGALRM),
raising as soon as the import is done.

SIGTERM (``kill``, a cluster scheduler) is handled exactly like SIGINT; only the exit
status differs: :func:`exit_status` is 128 + the first signal's number (130 for
SIGINT, 143 for SIGTERM), as a shell reports a process killed by it. The state is
process-wide because a signal is.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_received = 0
"""The first signal received since :func:`install`; 0 for none."""
_deferred = False
_RETRY_S = 0.005
"""How soon to look again whether an import that a signal interrupted is done."""
_alarm_previous: Callable[..., Any] | int | None = None
_alarm_set = False


def _handle(signum: int, frame: FrameType | None) -> None:
    global _received
    _received = _received or signum
    if not _deferred:
        _raise_outside_imports(frame)


def _importing(frame: FrameType | None) -> bool:
    """Whether an import is on the stack (importlib's frames sit under every module's body)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _raise_outside_imports(frame: FrameType | None) -> None:
    global _alarm_previous, _alarm_set
    if not _importing(frame):
        raise KeyboardInterrupt
    if not _alarm_set:
        _alarm_previous, _alarm_set = signal.signal(signal.SIGALRM, _retry), True
    signal.setitimer(signal.ITIMER_REAL, _RETRY_S)


def _retry(signum: int, frame: FrameType | None) -> None:
    if _received and not _deferred:  # inside deferred() the code polls requested() itself
        _raise_outside_imports(frame)


def _cancel_retry() -> None:
    global _alarm_set
    if _alarm_set:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, _alarm_previous if _alarm_previous is not None else signal.SIG_DFL)
        _alarm_set = False


def install(defer: bool = False) -> dict[int, Callable[..., Any] | int | None]:
    """Handle SIGINT and SIGTERM here (also when SIGINT was inherited as ignored).

    Args:
        defer: only record signals from now on, as inside :func:`deferred` (sweep
            workers, which poll between and during their runs).

    Returns:
        The handlers that were in place, for :func:`restore`.
    """
    global _received, _deferred
    _received, _deferred = 0, defer
    previous: dict[int, Callable[..., Any] | int | None] = {}
    for number in SIGNALS:
        previous[number] = signal.getsignal(number)
        signal.signal(number, _handle)
    return previous


def restore(previous: dict[int, Callable[..., Any] | int | None]) -> None:
    """Put back the handlers :func:`install` returned (and stop a pending look at an import)."""
    _cancel_retry()
    for number, handler in previous.items():
        signal.signal(number, handler if handler is not None else signal.SIG_DFL)


def requested() -> bool:
    """Whether SIGINT or SIGTERM arrived since :func:`install`."""
    return _received != 0


def exit_status() -> int:
    """128 + the number of the signal received (130 when none was, as for Ctrl-C)."""
    return 128 + (_received or signal.SIGINT)


def signal_name() -> str:
    """``SIGINT`` or ``SIGTERM``: the signal received."""
    return signal.Signals(_received or signal.SIGINT).name


@contextmanager
def deferred() -> Iterator[None]:
    """Inside, a signal is only recorded; the code polls :func:`requested` (raises at once if one came)."""
    global _deferred
    before = _deferred
    _deferred = True
    try:
        if _received:
            raise KeyboardInterrupt
        yield
    finally:
        _deferred = before
