"""packexplore's simulation: the ground-truth world, pymunk robots, lidar, the connectivity
monitor, maps and scenarios, the episode loop and its recording."""
