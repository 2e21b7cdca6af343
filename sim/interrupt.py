"""Ctrl-C that survives native code.

A ``KeyboardInterrupt`` raised inside native code is lost: ipopt (through CasADi)
catches it and reports a failed solve, and pymunk's cffi callbacks print it with a
traceback and carry on. So the handler installed here only records the signal; the
episode loop asks :func:`requested` at every physics step and after every solve and
raises ``KeyboardInterrupt`` itself, in Python. The flag is process-wide because a
signal is.
"""

from __future__ import annotations

import signal
from types import FrameType

_requested = False


def _handle(signum: int, frame: FrameType | None) -> None:
    global _requested
    _requested = True


def install() -> None:
    """Handle SIGINT here (also when the process was started with SIGINT ignored)."""
    global _requested
    _requested = False
    signal.signal(signal.SIGINT, _handle)


def requested() -> bool:
    """Whether SIGINT arrived since :func:`install`."""
    return _requested
