"""Experiment grids: planners x maps x N x R_c x seeds (x comm models), from the command line, a TOML, or a preset.

A grid TOML (every key optional; defaults are the ``Grid`` fields)::

    planners = ["pack", "population"]
    maps = ["paper-sparse", "paper-dense"]   # scenario names or files
    robots = [2, 3, 5]
    rc = [30.0, 35.0, 40.0]
    seeds = [0, 1, 2]
    comm_models = ["disc", "line-of-sight"]   # [comm] model; absent: each scenario's own
    coverage_target = 0.9
    wall_limit = 600.0                        # seconds per run; 0 for none
    [max_iterations]                          # per planner; others keep the scenario's
    population = 2000

A run's seed sets both ``[run] seed`` (the population draws) and ``[map] seed`` (the
generated map): the pack planner is deterministic, so the spread over seeds is the
spread over maps of the same kind.
"""

from __future__ import annotations

import difflib
import itertools
import math
import stat
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from sim.config import MAX_ITERATIONS, MAX_ROBOTS
from sim.scenario import MAX_INT, MAX_SCENARIO_BYTES, PARSE_FAILURES, ScenarioError, _unknown_key, parse_failure

MAX_VALUES = 10_000
"""Most values one grid key may list (a sweep of that many runs per axis is already years)."""


@dataclass(frozen=True, order=True)
class RunKey:
    """One run of a sweep; ``str(key)`` is the row's ``key`` column."""

    planner: str
    scenario: str
    robots: int
    rc: float
    seed: int
    comm_model: str | None = None
    """``[comm] model``; None: the scenario's own (the key then names no model)."""
    base_speed: float | None = None
    """``[base] speed`` of the run [map units/s]; None keeps the scenario's (the key then reads as before)."""

    def __str__(self) -> str:
        model = "" if self.comm_model is None else f"|{self.comm_model}"
        base = "" if self.base_speed is None else f"|base{self.base_speed:g}"
        return f"{self.planner}|{self.scenario}|N{self.robots}|rc{self.rc:g}|s{self.seed}{model}{base}"


@dataclass(frozen=True)
class Grid:
    """What a sweep runs.

    Attributes:
        planners: registered planner names.
        maps: scenario names (``scenarios/``) or files.
        robots: N values.
        rc: R_c values [map units].
        seeds: run seeds (also the map seeds).
        comm_models: ``[comm] model`` values (``core.comm.COMM_MODELS``); empty: each
            scenario's own model, and the keys name none.
        base_speeds: ``[base] speed`` values [map units/s], for scenarios with a ``[base]``
            (issue #16); ``(None,)`` keeps each scenario's own.
        coverage_target: every run stops at this coverage.
        max_iterations: per-planner iteration limit; a planner not listed keeps the scenario's.
        wall_limit: a run is cut after this many wall seconds (its row says ``wall limit``);
            0 for none [s].
    """

    planners: tuple[str, ...] = ("pack",)
    maps: tuple[str, ...] = ("paper-sparse",)
    robots: tuple[int, ...] = (5,)
    rc: tuple[float, ...] = (35.0,)
    seeds: tuple[int, ...] = (0,)
    comm_models: tuple[str, ...] = ()
    base_speeds: tuple[float | None, ...] = (None,)
    coverage_target: float = 0.9
    max_iterations: dict[str, int] = field(default_factory=dict)
    wall_limit: float = 0.0

    def keys(self) -> list[RunKey]:
        """Every run, in a stable order."""
        return [
            RunKey(planner, scenario, int(robots), float(rc), int(seed), model,
                   None if speed is None else float(speed))
            for planner, scenario, robots, rc, seed, model, speed in itertools.product(
                self.planners, self.maps, self.robots, self.rc, self.seeds, self.comm_models or (None,),
                self.base_speeds,
            )
        ]


def load_grid(path: Path) -> Grid:
    """Read a grid TOML; one-line :class:`ScenarioError` for a bad file or key."""
    try:
        status = Path(path).stat()
    except OSError as error:
        raise ScenarioError(f"{path}: cannot be read ({error.strerror})") from None
    if not stat.S_ISREG(status.st_mode):  # reading a FIFO would wait for a writer forever, a device never ends
        raise ScenarioError(f"{path}: not a regular file; expected a grid TOML file")
    if status.st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{path}: {status.st_size} bytes; a grid file is at most {MAX_SCENARIO_BYTES}")
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot be read ({error})") from None
    except PARSE_FAILURES as error:  # TOMLDecodeError is a ValueError
        raise ScenarioError(f"{path}: not valid TOML ({parse_failure(error)})") from None
    return grid_from_dict(data, str(path))


def grid_from_dict(data: dict[str, Any], source: str = "<grid>") -> Grid:
    """A :class:`Grid` from plain data, checked key by key."""
    known = {f.name for f in fields(Grid)}
    values: dict[str, Any] = {}
    for key, value in data.items():
        if key not in known:
            raise _unknown_key(key, known, source)
        values[key] = _checked(key, value, source)
    grid = Grid(**values)
    _check_max_iterations(grid, source)
    return grid


def _check_max_iterations(grid: Grid, source: str) -> None:
    """Every planner named in ``max_iterations`` is a registered one (a typo would be ignored silently)."""
    import planner.baselines  # noqa: F401  (registers population, frontier, fixed-base)
    from planner.interface import known_planners

    known = known_planners()
    for name in grid.max_iterations:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"known planners: {', '.join(known)}"
            raise ScenarioError(f"{source}: max_iterations: unknown planner {name!r}; {hint}")


def _checked(key: str, value: Any, source: str) -> Any:
    def bad(accepted: str) -> ScenarioError:
        shown = repr(value)  # a list of a million seeds, or a 4000-digit integer, is cut short
        return ScenarioError(f"{source}: {key} = {shown if len(shown) <= 80 else shown[:77] + '...'}: "
                             f"expected {accepted}")

    if key in ("planners", "maps"):
        if not isinstance(value, list | tuple) or not value or not all(isinstance(v, str) and v for v in value):
            raise bad("a non-empty list of strings")
        return tuple(value)
    if key == "comm_models":
        from core.comm import COMM_MODELS

        if not isinstance(value, list | tuple) or not value or not all(
                isinstance(v, str) and v in COMM_MODELS for v in value):
            raise bad(f"a list of comm models (at least one), each one of {', '.join(sorted(COMM_MODELS))}")
        return tuple(value)
    if key in ("robots", "seeds"):
        if not isinstance(value, list | tuple) or not value or not all(type(v) is int for v in value):
            raise bad("a non-empty list of integers")
        if key == "robots" and not all(1 <= v <= MAX_ROBOTS for v in value):
            raise bad(f"robot counts from 1 to {MAX_ROBOTS}")
        if key == "seeds" and not all(0 <= v <= MAX_INT for v in value):
            raise bad(f"seeds from 0 to {MAX_INT}")
        if len(value) > MAX_VALUES:
            raise bad(f"at most {MAX_VALUES} values")
        return tuple(value)
    if key == "rc":
        if not isinstance(value, list | tuple) or not value or not all(_number(v) and v > 0 for v in value):
            raise bad("a non-empty list of finite numbers > 0")
        if len(value) > MAX_VALUES:
            raise bad(f"at most {MAX_VALUES} values")
        return tuple(float(v) for v in value)
    if key == "base_speeds":
        if not isinstance(value, list | tuple) or not value or not all(_number(v) and v >= 0 for v in value):
            raise bad("a non-empty list of speeds >= 0")
        if len(value) > MAX_VALUES:
            raise bad(f"at most {MAX_VALUES} values")
        return tuple(float(v) for v in value)
    if key == "coverage_target":
        if not (_number(value) and 0 < value <= 1):
            raise bad("a fraction in (0, 1]")
        return float(value)
    if key == "wall_limit":
        if not (_number(value) and value >= 0):
            raise bad("a finite number of seconds >= 0")
        return float(value)
    if key == "max_iterations":
        if not isinstance(value, dict) or not all(type(v) is int and 1 <= v <= MAX_ITERATIONS for v in value.values()):
            raise bad(f"a table of planner = integer from 1 to {MAX_ITERATIONS}")
        return dict(value)
    raise AssertionError(key)


def _number(value: Any) -> bool:
    """A finite int or float (not a bool, nor an integer beyond float's range)."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def parse_list(text: str, kind: type, flag: str) -> tuple[Any, ...]:
    """``"2,5,7"`` or a range ``"0-4"`` (integers) into a tuple; one-line error otherwise."""
    items: list[Any] = []
    too_long = None
    try:
        for part in text.split(","):
            part = part.strip()
            if kind is int and "-" in part[1:]:
                low, high = part.split("-", 1) if not part.startswith("-") else (part, part)
                span = range(int(low), int(high) + 1)
                if len(span) > MAX_VALUES:
                    too_long = part
                    break
                items.extend(span)
            elif part:
                items.append(kind(part))
    except ValueError:
        raise ScenarioError(f"{flag} {text!r}: expected a comma-separated list of {kind.__name__}s") from None
    if too_long is not None:
        raise ScenarioError(f"{flag} {text!r}: the range {too_long} has more than {MAX_VALUES} values")
    if not items:
        raise ScenarioError(f"{flag} {text!r}: expected at least one value")
    return tuple(items)


PAPER_N = (2, 3, 5, 7, 10, 14)
"""The pack sizes of the paper's figures (Fig. 6 draws 2, 5, 7, 10, 14; the text quotes 3)."""

PRESETS: dict[str, dict[str, Grid]] = {
    # About 10 minutes on 2 cores: one map, one seed, the pack over N and R_c, the
    # population method at the sizes of Fig. 9 (and 3, the paper's quoted number).
    "paper-quick": {
        "pack": Grid(
            planners=("pack",), maps=("paper-sparse",), robots=(2, 3, 5, 7, 10, 14), rc=(30.0, 35.0, 40.0),
            seeds=(0,), coverage_target=0.9, max_iterations={"pack": 200}, wall_limit=120.0,
        ),
        "baselines": Grid(
            planners=("population", "frontier", "fixed-base"), maps=("paper-sparse",), robots=(3, 5),
            rc=(35.0,), seeds=(0,), coverage_target=0.9,
            max_iterations={"population": 1500, "frontier": 200, "fixed-base": 200}, wall_limit=120.0,
        ),
    },
    # The full grid: 2-14 robots, R_c 30/35/40, both paper maps, 5 seeds.
    "paper": {
        "pack": Grid(
            planners=("pack",), maps=("paper-sparse", "paper-dense"), robots=PAPER_N, rc=(30.0, 35.0, 40.0),
            seeds=(0, 1, 2, 3, 4), coverage_target=0.9, max_iterations={"pack": 400}, wall_limit=600.0,
        ),
        "baselines": Grid(
            planners=("population",), maps=("paper-sparse", "paper-dense"), robots=(3, 5, 7),
            rc=(30.0, 35.0, 40.0), seeds=(0, 1, 2, 3, 4), coverage_target=0.8,
            max_iterations={"population": 3000}, wall_limit=600.0,
        ),
        "unconstrained": Grid(
            planners=("frontier", "fixed-base"), maps=("paper-sparse", "paper-dense"), robots=(3, 5),
            rc=(35.0,), seeds=(0, 1, 2, 3, 4), coverage_target=0.9,
            max_iterations={"frontier": 400, "fixed-base": 400}, wall_limit=600.0,
        ),
    },
}
"""Named sweeps (``packexplore sweep --preset NAME``): several grids written to one table."""


def preset_grids(name: str) -> list[Grid]:
    """The grids of preset ``name``; one-line error for an unknown one."""
    if name not in PRESETS:
        raise ScenarioError(f"--preset {name!r}: one of {', '.join(sorted(PRESETS))}")
    return list(PRESETS[name].values())


def with_overrides(grid: Grid, flags: dict[str, str] | None = None, **changes: Any) -> Grid:
    """``grid`` with the non-None ``changes`` applied, each checked as in a grid file.

    Args:
        flags: key -> how an error names it (the command-line flag); default the key.
    """
    values = {}
    for key, value in changes.items():
        if value is not None:
            values[key] = _checked(key, value, (flags or {}).get(key, key)) if key != "max_iterations" else value
    grid = replace(grid, **values)
    return grid
