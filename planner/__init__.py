"""packexplore's planners: they see the belief map and the robots' positions, never the world."""
