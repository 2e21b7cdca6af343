"""Ctrl-C that survives native code.

ipopt (through CasADi) catches a ``KeyboardInterrupt`` raised during a solve and
reports the solve as failed, so the interrupt would be lost and the run would go
on. The handler installed here also remembers the signal; the episode loop asks
:func:`requested` after every solve and raises ``KeyboardInterrupt`` itself.
The flag is process-wide because a signal is.
"""

from __future__ import annotations

import signal
from types import FrameType

_requested = False


def _handle(signum: int, frame: FrameType | None) -> None:
    global _requested
    _requested = True
    raise KeyboardInterrupt


def install() -> None:
    """Handle SIGINT here (also when the process was started with SIGINT ignored)."""
    global _requested
    _requested = False
    signal.signal(signal.SIGINT, _handle)


def requested() -> bool:
    """Whether SIGINT arrived since :func:`install`."""
    return _requested
