"""Configuration of the simulation's subsystems: one frozen dataclass each.

Every dataclass validates itself in ``__post_init__`` and raises
``ValueError("<field>=<value>: <what is accepted>")``; :mod:`sim.scenario`, the one
place that reads TOML, turns that into a one-line error naming the table and key.
Derived values are properties, never defaults computed from other defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from core.comm import COMM_MODELS, DiscModel, RadioParams

MAP_GENERATORS = ("sparse", "dense", "office", "maze", "empty")

MAX_ROBOTS = 256
"""Largest ``[pack] count``: the trajectory NLP and the pairwise link checks grow as N^2."""

MAX_RAYS = 100_000
"""Most rays a scan may be asked for (``ceil(2 pi R_s)`` is 72,800 at the largest map's diagonal)."""

MAX_LENGTH = 1e6
"""Largest length or speed a key takes [map units]: 100 times the largest map's diagonal.
An R_c this long leaves the pack unconstrained; a longer one only risks overflow."""

MAX_ITERATIONS = 10**7
"""Largest ``[run] max_iterations``."""

MIN_PHYSICS_DT = 1e-3
"""Smallest physics step [s]: a trajectory of T seconds takes T / physics_dt steps."""

MIN_SPEED = 0.1
"""Smallest ``[pack] max_speed`` [map units/s]: a move of length L takes L / (max_speed * physics_dt)
physics steps, so at 1e-6 a single 35-unit hop would take 7e8 of them (a run that never ends)."""

MAP_FILE_SUFFIXES = (".yaml", ".yml", ".pgm", ".png", ".json")
"""Map files ``[map] path`` can name: ROS map_server YAML, a bare PGM/PNG image, HouseExpo JSON."""


def require(condition: bool, name: str, value: object, accepted: str) -> None:
    """Raise the project's one-line ``ValueError`` unless ``condition`` holds."""
    if not condition:
        shown = int(value) if isinstance(value, float) and value.is_integer() and abs(value) < 1e15 else value
        raise ValueError(f"{name}={shown!r}: {accepted}")


@dataclass(frozen=True)
class WorldConfig:
    """The ground-truth map: a built-in generator, or a map file (``path``).

    When ``path`` is set, the map comes from the file (see ``sim/maps``) and
    ``width``, ``height``, ``generator``, ``seed`` and ``obstacles`` are ignored.

    Attributes:
        width: map width m [map units = cells].
        height: map height n [map units = cells].
        generator: built-in map generator, one of ``MAP_GENERATORS``.
        seed: seed of the map generator; the same seed gives the same map.
        obstacles: how many obstacles (``sparse``/``dense``); None for the generator's default.
        start: ``(x, y)`` centre of the start area the generator keeps free and where
            the default formation stands; None for ``(40, 40)``, or for a map file the
            free cell of greatest clearance in its largest free region [map units].
        polygons: extra obstacles, each a list of ``[x, y]`` vertices [map units].
        path: map file, one of ``MAP_FILE_SUFFIXES``; relative to the scenario file's
            folder (or to the working directory for ``--map``); None for the generator.
        scale: map units per pixel (raster cell) of a map file, e.g. 2 explores a
            250x250 map drawn at 0.1 m as a 500x500 world at the paper's R_s/R_c.
        threshold: a bare PGM/PNG pixel is an obstacle when its darkness
            ``(255 - value) / 255`` exceeds this, free otherwise.
        pixels_per_metre: raster resolution a HouseExpo JSON plan is drawn at [1/m].
        despeckle: a map file's occupied specks of at most this many pixels (8-connected, away from
            unknown pixels) and unknown specks of at most as many (8-connected, only free pixels
            around) become free before tracing; 0 keeps every pixel [pixels].
    """

    width: int = 512
    height: int = 512
    generator: str = "sparse"
    seed: int = 1
    obstacles: int | None = None
    start: tuple[float, float] | None = None
    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    path: str | None = None
    scale: float = 1.0
    threshold: float = 0.5
    pixels_per_metre: float = 20.0
    despeckle: int = 0

    def __post_init__(self) -> None:
        require(self.width >= 16, "width", self.width, "an integer >= 16")
        require(self.height >= 16, "height", self.height, "an integer >= 16")
        require(self.width * self.height <= 8192**2, "width", self.width, "width*height at most 8192^2")
        require(self.generator in MAP_GENERATORS, "generator", self.generator, f"one of {', '.join(MAP_GENERATORS)}")
        require(self.seed >= 0, "seed", self.seed, "an integer >= 0")
        most = self.width * self.height // 64  # an obstacle and its gap need far more than 8x8 cells
        require(self.obstacles is None or 0 <= self.obstacles <= most, "obstacles", self.obstacles,
                f"an integer from 0 to width*height/64 = {most}")  # fmt: skip
        if self.path is not None:
            accepted = f"a map file ending in {', '.join(MAP_FILE_SUFFIXES)}"
            require(Path(self.path).suffix.lower() in MAP_FILE_SUFFIXES, "path", self.path, accepted)
        require(0 < self.scale <= 64, "scale", self.scale, "map units per pixel, a number in (0, 64]")
        require(0 <= self.threshold <= 1, "threshold", self.threshold, "a fraction in [0, 1]")
        require(0 < self.pixels_per_metre <= 1000, "pixels_per_metre", self.pixels_per_metre, "a number in (0, 1000]")
        require(0 <= self.despeckle <= 10_000, "despeckle", self.despeckle, "an integer from 0 to 10000 (pixels)")
        if self.start is not None and self.path is None:  # a map file's size is known only once it is loaded
            x, y = self.start
            require(0 < x < self.width and 0 < y < self.height, "start", list(self.start), "a point inside the map")

    @property
    def start_point(self) -> tuple[float, float]:
        """Centre of the start area [map units]."""
        return self.start if self.start is not None else (40.0, 40.0)


@dataclass(frozen=True)
class PackConfig:
    """The robots.

    Attributes:
        count: number of robots N.
        radius: robot radius [map units].
        max_speed: speed cap [map units/s].
        starts: explicit start positions, N pairs ``[x, y]`` [map units]; None for the
            default formation, a compact grid around the map's start point.
        spacing: the start grid's gap: distance between neighbours in the default
            formation [map units]; not the minimum separation (``planner.spec.Ranges``).
    """

    count: int = 5
    radius: float = 2.0
    max_speed: float = 10.0
    starts: tuple[tuple[float, float], ...] | None = None
    spacing: float = 10.0

    def __post_init__(self) -> None:
        require(1 <= self.count <= MAX_ROBOTS, "count", self.count, f"an integer from 1 to {MAX_ROBOTS}")
        require(0 < self.radius <= MAX_LENGTH, "radius", self.radius, f"a number in (0, {MAX_LENGTH:g}]")
        require(MIN_SPEED <= self.max_speed <= MAX_LENGTH, "max_speed", self.max_speed,
                f"a number in [{MIN_SPEED:g}, {MAX_LENGTH:g}]")  # fmt: skip
        require(self.spacing <= MAX_LENGTH, "spacing", self.spacing, f"a number <= {MAX_LENGTH:g}")
        require(self.spacing > 2 * self.radius, "spacing", self.spacing, f"a number > 2*radius = {2 * self.radius}")
        if self.starts is not None:
            require(
                len(self.starts) == self.count, "starts", f"{len(self.starts)} positions", f"exactly count={self.count}"
            )


@dataclass(frozen=True)
class SensingConfig:
    """The 360-degree lidar.

    Attributes:
        range: sensing range R_s [map units].
        rays: rays per scan; 0 picks ``ceil(2*pi*range)``, so neighbouring rays are
            at most one cell apart at full range.
        every: scan every this many physics steps while moving.
    """

    range: float = 20.0
    rays: int = 0
    every: int = 10

    def __post_init__(self) -> None:
        require(0 < self.range <= MAX_LENGTH, "range", self.range, f"a number in (0, {MAX_LENGTH:g}]")
        most = max(MAX_RAYS, self.min_rays)
        require(self.rays == 0 or self.min_rays <= self.rays <= most, "rays", self.rays,
                f"0 (auto) or from {self.min_rays} to {most}")  # fmt: skip
        require(self.every >= 1, "every", self.every, "an integer >= 1")

    @property
    def min_rays(self) -> int:
        """Fewest rays keeping neighbours one cell apart at full range: ``ceil(2*pi*R_s)``."""
        return math.ceil(2 * math.pi * self.range)

    @property
    def ray_count(self) -> int:
        """Rays per scan actually used."""
        return self.rays or self.min_rays


@dataclass(frozen=True)
class CommConfig:
    """Communication.

    Attributes:
        range: communication range R_c [map units]; in free space no two robots further
            apart are linked.
        model: the comm model that decides which robots are linked, one of
            ``core.comm.COMM_MODELS``: ``"disc"`` (the paper's: every pair within R_c),
            ``"line-of-sight"``, ``"path-loss"`` or ``"path-loss-thickness"``.
        monitor_model: the model the connectivity monitor and the recorded links judge
            by, when it differs from the one the pack plans with (None: ``model``); e.g.
            a pack planned with the disc, monitored with line of sight.
        exponent: n, the path-loss exponent.
        wall_loss_db: WAF, the path-loss model's loss per wall [dB].
        thickness_loss_db: the thickness variant's loss per map unit inside obstacles [dB].
        threshold_db: the least signal of a link, relative to P_ref = 0 dB (the free-space
            signal at R_c) [dB]; at most 0, since the planner plans within R_c.
    """

    range: float = 35.0
    model: str = DiscModel.name
    monitor_model: str | None = None
    exponent: float = 2.5
    wall_loss_db: float = 20.0
    thickness_loss_db: float = 10.0
    threshold_db: float = 0.0

    def __post_init__(self) -> None:
        known = f"one of {', '.join(sorted(COMM_MODELS))}"
        require(0 < self.range <= MAX_LENGTH, "range", self.range, f"a number in (0, {MAX_LENGTH:g}]")
        require(self.model in COMM_MODELS, "model", self.model, known)
        require(self.monitor_model is None or self.monitor_model in COMM_MODELS, "monitor_model",
                self.monitor_model, known)  # fmt: skip
        require(0 < self.exponent <= 10, "exponent", self.exponent, "a number in (0, 10]")
        require(0 <= self.wall_loss_db <= 200, "wall_loss_db", self.wall_loss_db, "dB in [0, 200]")
        require(0 <= self.thickness_loss_db <= 200, "thickness_loss_db", self.thickness_loss_db, "dB in [0, 200]")
        require(-60 <= self.threshold_db <= 0, "threshold_db", self.threshold_db,
                "dB in [-60, 0] (relative to P_ref; the planner plans within R_c)")  # fmt: skip
        # The path-loss models' free-space range R_c 10^(-threshold / (10 n)) must stay a length:
        # a small n with a threshold below 0 would overflow it.
        if self.threshold_db < 0:
            headroom = math.log10(MAX_LENGTH / self.range)  # decades between R_c and the longest length
            least = -self.threshold_db / (10 * headroom) if headroom > 0 else math.inf
            require(self.exponent >= least, "exponent", self.exponent,
                    f"with threshold_db = {self.threshold_db:g} and range = {self.range:g}, a number >= {least:.3g} "
                    f"(so that the free-space range R_c*10^(-threshold_db/(10*exponent)) is <= {MAX_LENGTH:g})")

    @property
    def radio(self) -> RadioParams:
        """The path-loss models' parameters."""
        return RadioParams(self.exponent, self.wall_loss_db, self.thickness_loss_db, self.threshold_db)

    @property
    def monitored(self) -> str:
        """The model the monitor judges links by: ``monitor_model``, or ``model``."""
        return self.monitor_model if self.monitor_model is not None else self.model


@dataclass(frozen=True)
class RunConfig:
    """One episode.

    Attributes:
        coverage_target: stop when coverage reaches this fraction.
        max_iterations: stop after this many planning rounds.
        planner: which planner drives the pack (``pack`` is the paper's method).
        seed: seed of the run's random generator (planners that draw, e.g. population).
        physics_dt: fixed physics step [s]; ``max_speed * physics_dt`` must stay below
            the robot radius, so a robot cannot tunnel through a thin wall.
        physics_substeps: pymunk steps per control step; a robot overlaps an obstacle
            by at most ``max_speed * physics_dt / physics_substeps`` before contact resolves.
        deviation_limit: a robot further than this from its trajectory halts the pack
            (delta) [map units].
    """

    coverage_target: float = 0.99
    max_iterations: int = 400
    planner: str = "pack"
    seed: int = 0
    physics_dt: float = 0.05
    physics_substeps: int = 4
    deviation_limit: float = 0.35

    def __post_init__(self) -> None:
        require(0 < self.coverage_target <= 1, "coverage_target", self.coverage_target, "a fraction in (0, 1]")
        require(1 <= self.max_iterations <= MAX_ITERATIONS, "max_iterations", self.max_iterations,
                f"an integer from 1 to {MAX_ITERATIONS}")  # fmt: skip
        require(self.seed >= 0, "seed", self.seed, "an integer >= 0")
        require(MIN_PHYSICS_DT <= self.physics_dt <= 1, "physics_dt", self.physics_dt,
                f"seconds from {MIN_PHYSICS_DT} to 1")  # fmt: skip
        require(1 <= self.physics_substeps <= 64, "physics_substeps", self.physics_substeps, "an integer from 1 to 64")
        require(0 < self.deviation_limit <= MAX_LENGTH, "deviation_limit", self.deviation_limit,
                f"a number in (0, {MAX_LENGTH:g}]")  # fmt: skip


@dataclass(frozen=True)
class ExpectConfig:
    """What a scripted scenario promises; the scenario test suite checks it.

    Attributes:
        coverage: coverage to reach; None for no expectation.
        by_iteration: ... no later than this iteration; None for any.
        max_violations: connectivity violations allowed.
        max_reconnect_s: longest ``time_to_reconnect_s`` of any scripted event [s]; None for
            no expectation.
    """

    coverage: float | None = None
    by_iteration: int | None = None
    max_violations: int = 0
    max_reconnect_s: float | None = None

    def __post_init__(self) -> None:
        require(self.coverage is None or 0 < self.coverage <= 1, "coverage", self.coverage, "a fraction in (0, 1]")
        require(self.by_iteration is None or self.by_iteration >= 1, "by_iteration", self.by_iteration, ">= 1")
        require(self.max_violations >= 0, "max_violations", self.max_violations, "an integer >= 0")
        require(self.max_reconnect_s is None or self.max_reconnect_s >= 0, "max_reconnect_s", self.max_reconnect_s,
                "seconds >= 0")  # fmt: skip
