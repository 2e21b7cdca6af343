"""packexplore's application: the command line, runs, sweeps, experiments, figures and pictures.

It stands on ``sim`` (the episode), ``planner`` and ``trajopt``; nothing imports it back.
"""

from importlib.metadata import version

__version__ = version("packexplore")
"""The installed distribution's version; pyproject.toml is the one place it is written."""
