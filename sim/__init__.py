"""packexplore's simulation: the ground-truth world, pymunk robots, lidar, scenarios and the CLI."""

__version__ = "0.1.0"
