"""packexplore's kernel: what every layer shares and nothing else.

The grid conventions (``core.grid``), the array aliases and the scan type
(``core.types``), and the comm model (``core.comm``). It imports only numpy and
shapely, so the ground truth (``sim``), the planner and the trajectory optimiser can
all stand on it without standing on each other.
"""
