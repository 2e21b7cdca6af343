"""Loggers: one tree under ``packexplore``, one child per module.

The logger of module ``sim.loop`` is ``packexplore.sim.loop``, of ``planner.pack``
``packexplore.planner.pack``; the application's modules (``packexplore.sweep``) are
already in the tree. So ``logging.getLogger("packexplore")`` holds everything, and
``packexplore.sim`` or ``packexplore.trajopt`` selects one layer.

Levels: DEBUG for detail (each solve, each map traced), INFO for what a run does
(one line per iteration, mode switches, halts, fallbacks, the end, each finished sweep
run). WARNING and above are for what should not happen; nothing in a correct run logs
there, so the CLI's default level (WARNING) leaves its output as it was.

Library code only logs. It never adds a handler or sets a level: the CLI does that
(``packexplore -v``), and a program that uses the packages configures logging itself.
The ``NullHandler`` below is the standard library's recipe for libraries: without it,
Python's last-resort handler would print WARNING records to stderr unasked.
"""

from __future__ import annotations

import logging

ROOT = "packexplore"

logging.getLogger(ROOT).addHandler(logging.NullHandler())


def get_logger(module: str) -> logging.Logger:
    """The logger of the module named ``module`` (pass ``__name__``).

    >>> get_logger("sim.loop").name, get_logger("packexplore.sweep").name
    ('packexplore.sim.loop', 'packexplore.sweep')
    """
    name = module if module == ROOT or module.startswith(f"{ROOT}.") else f"{ROOT}.{module}"
    return logging.getLogger(name)
