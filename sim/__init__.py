"""packexplore's simulation: the ground-truth world, pymunk robots, lidar, scenarios and the CLI."""

from importlib.metadata import version

__version__ = version("packexplore")
"""The installed distribution's version; pyproject.toml is the one place it is written."""
