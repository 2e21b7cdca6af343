"""Scenario files: the one place that reads TOML.

A scenario has one table per subsystem; every key is optional and defaults to the
built-in scenario, ``paper-sparse`` (512x512 sparse map, R_s 20, R_c 35, 5 robots)::

    name = "paper-sparse"
    [map]       # WorldConfig:   width, height, generator, seed, obstacles, start, polygons
    [pack]      # PackConfig:    count, radius, max_speed, starts, spacing
    [sensing]   # SensingConfig: range, rays, every
    [comm]      # CommConfig:    range, model, monitor_model, exponent, wall_loss_db,
                #                thickness_loss_db, threshold_db
    [planner]   # PlannerConfig  (planner/config.py)
    [trajopt]   # TrajOptConfig  (trajopt/)
    [run]       # RunConfig:     coverage_target, max_iterations, planner, seed, physics_dt, deviation_limit
    [expect]    # ExpectConfig:  coverage, by_iteration, max_violations, max_reconnect_s
    [base]      # BaseConfig:    route, speed, start_time, loop, radius (sim/base.py; none by default)
    [[events]]  # EventConfig:   kind, at | at_iteration, robot | range | position (sim/events.py)

Unknown keys are rejected with a "did you mean" hint, and every bad value gets a
one-line :class:`ScenarioError` naming the file, the key and the value.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib.resources
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from core.log import get_logger
from planner.config import PlannerConfig
from sim.base import BaseConfig
from sim.config import CommConfig, ExpectConfig, PackConfig, RunConfig, SensingConfig, WorldConfig
from sim.events import EventConfig
from trajopt.types import TrajOptConfig

# A wheel or an editable install puts the package on disk, never in a zip, so its folder is a Path.
SCENARIO_DIR = Path(str(importlib.resources.files("sim.scenarios")))
"""Where named scenarios (``packexplore run paper-dense``) are looked up (``scenarios/``, as ``sim.scenarios``)."""

DEFAULT_NAME = "paper-sparse"

MAX_SCENARIO_BYTES = 16 << 20
"""A scenario is a page of TOML (polygons make it longer); larger files are refused unread."""


class ScenarioError(ValueError):
    """A scenario that cannot be used; ``str()`` is the one-line message."""


PARSE_FAILURES = (ValueError, RecursionError)
"""What the standard parsers (tomllib, json, PyYAML) raise on a text they cannot read besides
their own error class: ``ValueError`` for an integer of more than 4300 digits, ``RecursionError``
for brackets nested a thousand deep. Every reader of a structured file catches these too."""


def parse_failure(error: BaseException) -> str:
    """The reason a text could not be parsed, in a few words, without the parser's advice to the programmer."""
    if isinstance(error, RecursionError):
        return "nested too deeply"
    return str(error).splitlines()[0].split("; use sys.")[0] if str(error) else type(error).__name__


@dataclass(frozen=True)
class Scenario:
    """A whole experiment: the world, the pack, its sensors and radio, the planner, the run."""

    name: str = DEFAULT_NAME
    world: WorldConfig = field(default_factory=WorldConfig)
    pack: PackConfig = field(default_factory=PackConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    comm: CommConfig = field(default_factory=CommConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    trajopt: TrajOptConfig = field(default_factory=TrajOptConfig)
    run: RunConfig = field(default_factory=RunConfig)
    expect: ExpectConfig = field(default_factory=ExpectConfig)
    base: BaseConfig = field(default_factory=BaseConfig)
    events: tuple[EventConfig, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain TOML-ready data (None values and ``HIDDEN_DEFAULTS`` left out)."""
        data: dict[str, Any] = {"name": self.name}
        for table, attribute in TABLES.items():
            values = dataclasses.asdict(getattr(self, attribute))
            data[table] = {
                key: _plain(value)
                for key, value in values.items()
                if value is not None and ((table, key) not in HIDDEN_DEFAULTS or HIDDEN_DEFAULTS[table, key] != value)
            }
        if not self.base.present:
            del data["base"]  # no [base] table: an unchanged scenario keeps its text and hash
        if self.events:
            data["events"] = [
                {key: _plain(value) for key, value in dataclasses.asdict(event).items() if value is not None}
                for event in self.events
            ]
        return data

    def to_toml(self) -> str:
        """The resolved scenario as a TOML document that :func:`parse_scenario` reads back."""
        return tomli_w.dumps(self.to_dict())

    def replace(self, source: str = "command line", **changes: Any) -> Scenario:
        """A copy with some keys changed, e.g. ``replace(pack={"count": 3})``, re-validated
        (``events`` takes the whole list of event tables)."""
        data = self.to_dict()
        for table, values in changes.items():
            if table == "events":
                data["events"] = values
            else:
                data.setdefault(table, {}).update(values)
        return parse_scenario(data, source)


TABLES: dict[str, str] = {
    "map": "world",
    "pack": "pack",
    "sensing": "sensing",
    "comm": "comm",
    "planner": "planner",
    "trajopt": "trajopt",
    "run": "run",
    "expect": "expect",
    "base": "base",
}
"""TOML table name -> Scenario attribute."""

HIDDEN_DEFAULTS: dict[tuple[str, str], Any] = {
    ("comm", "model"): "disc", ("comm", "exponent"): 2.5, ("comm", "wall_loss_db"): 20.0,
    ("comm", "thickness_loss_db"): 10.0, ("comm", "threshold_db"): 0.0, ("planner", "refuse_futile"): False,
    ("planner", "refuse_repeats"): False, ("planner", "rewind_after"): 15,
    ("planner", "outline"): "traced", ("planner", "tether_guard"): False, ("planner", "exact_spacing"): False,
    ("planner", "skip_creeps"): False, ("planner", "spare_journeys"): True,
    ("planner", "dash"): True, ("planner", "scrap_gain"): 0.2, ("planner", "dash_to"): "goal",
    ("planner", "scrap_goals"): True, ("planner", "hop_scale"): 2.0, ("planner", "hop_rings"): True,
    ("planner", "verify_unreachable"): True, ("planner", "swath_gain"): "off", ("planner", "squeeze"): True,
    ("planner", "sweep"): False, ("map", "despeckle"): 0,
}  # fmt: skip
"""``(table, key)`` -> default of keys added after results were published: the resolved
scenario leaves them out while they hold that default, so an unchanged scenario keeps its
text, hence its recording id and its sweep ``scenario_hash``."""


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(item) for item in value]
    return value


def _unknown_key(key: str, known: typing.Iterable[str], where: str) -> ScenarioError:
    known = sorted(known)
    close = difflib.get_close_matches(key, known, n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"known keys: {', '.join(known)}"
    return ScenarioError(f"{where}: unknown key {key!r}; {hint}")


MAX_INT = 2**63 - 1
"""Largest integer a scenario key takes (TOML's own limit; results tables store int64)."""


def _type_name(kind: Any) -> str:
    origin = typing.get_origin(kind)
    if origin in (types.UnionType, typing.Union):
        return " or ".join(_type_name(arg) for arg in typing.get_args(kind) if arg is not type(None))
    if origin is tuple:
        args = typing.get_args(kind)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of ({_type_name(args[0])})"
        return f"a list of {len(args)} ({', '.join(_type_name(a) for a in args)})"
    names = {int: "an integer", float: "a finite number", bool: "true or false", str: "a string"}
    return names.get(kind, str(kind))


def _coerce(value: Any, kind: Any) -> Any:
    """Check ``value`` against the annotation ``kind``; raise ``TypeError`` on a mismatch."""
    origin = typing.get_origin(kind)
    if origin in (types.UnionType, typing.Union):
        for arg in typing.get_args(kind):
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg)
            except TypeError:
                pass
        raise TypeError
    if origin is tuple:
        args = typing.get_args(kind)
        if not isinstance(value, list):
            raise TypeError
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(item, args[0]) for item in value)
        if len(value) != len(args):
            raise TypeError
        return tuple(_coerce(item, arg) for item, arg in zip(value, args, strict=True))
    if kind is bool:
        if not isinstance(value, bool):
            raise TypeError
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int) or abs(value) > MAX_INT:
            raise TypeError
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TypeError
        try:
            number = float(value)
        except OverflowError:  # an integer beyond float's range (TOML's integers have no bound)
            raise TypeError from None
        if not math.isfinite(number):
            raise TypeError  # TOML has inf and nan; no quantity here is infinite
        return number
    if kind is str:
        if not isinstance(value, str):
            raise TypeError
        return value
    raise TypeError


def _build_table(cls: type, values: Any, where: str) -> Any:
    if not isinstance(values, dict):
        raise ScenarioError(f"{where}: expected a table, got {values!r}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in values.items():
        if key not in known:
            raise _unknown_key(key, known, where)
        try:
            kwargs[key] = _coerce(value, hints[key])
        except TypeError:
            shown = repr(value)  # a 400-digit integer or a long list, cut short
            shown = shown if len(shown) <= 100 else f"{shown[:97]}..."
            raise ScenarioError(f"{where} {key} = {shown}: expected {_type_name(hints[key])}") from None
    for required in dataclasses.fields(cls):  # e.g. an [[events]] table without its kind
        missing = required.default is dataclasses.MISSING and required.default_factory is dataclasses.MISSING
        if missing and required.name not in kwargs:
            raise ScenarioError(f"{where}: missing key {required.name!r}; expected {_type_name(hints[required.name])}"
                                f"{getattr(cls, 'ACCEPTED', {}).get(required.name, '')}")  # fmt: skip
    try:
        return cls(**kwargs)
    except ValueError as error:
        raise ScenarioError(f"{where} {error}") from None


def parse_scenario(data: dict[str, Any], source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from parsed TOML ``data``; ``source`` names it in errors."""
    known = {"name", "events", *TABLES}
    for key in data:
        if key not in known:
            raise _unknown_key(key, known, source)
    name = data.get("name", Path(source).stem if source.endswith(".toml") else DEFAULT_NAME)
    if not isinstance(name, str) or not name.strip() or len(name) > 200 or not name.isprintable():
        raise ScenarioError(
            f"{source}: name = {name!r}: expected a non-empty printable string of at most 200 characters")
    sections = {
        attribute: _build_table(
            typing.get_type_hints(Scenario)[attribute], data.get(table, {}), f"{source}: [{table}]"
        )
        for table, attribute in TABLES.items()
    }
    events = data.get("events", [])
    if not isinstance(events, list):
        raise ScenarioError(f"{source}: events = {events!r}: expected [[events]] tables")
    scenario = Scenario(
        name=name,
        events=tuple(
            _build_table(EventConfig, event, f"{source}: [[events]][{index}]") for index, event in enumerate(events)
        ),
        **sections,
    )
    from sim.validate import check_scenario  # it imports this module

    check_scenario(scenario, source)
    return scenario


def resolve_path(spec: str | Path) -> Path:
    """A scenario file path: ``spec`` itself, or ``scenarios/<spec>.toml`` for a bare name."""
    try:
        return _resolve_path(spec)
    except OSError as error:  # a name too long for the file system, say
        raise ScenarioError(f"scenario {str(spec)[:100]!r}: cannot be read ({error.strerror})") from None


def _resolve_path(spec: str | Path) -> Path:
    path = Path(spec)
    if path.suffix != ".toml" and not path.exists():
        named = SCENARIO_DIR / f"{spec}.toml"
        if named.exists():
            return named
        available = ", ".join(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")))
        raise ScenarioError(f"scenario {str(spec)!r}: no such file or named scenario; named ones: {available}")
    if not path.exists():
        raise ScenarioError(f"scenario {str(spec)!r}: no such file")
    if not path.is_file():
        raise ScenarioError(f"scenario {str(spec)!r}: not a regular file; expected a TOML scenario file")
    return path


def load_scenario(spec: str | Path | None = None) -> Scenario:
    """Read a scenario file (or a named one from ``scenarios/``); None gives the built-in default."""
    if spec is None:
        return Scenario()
    path = resolve_path(spec)
    if path.stat().st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{path}: {path.stat().st_size} bytes; a scenario file is at most {MAX_SCENARIO_BYTES}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot be read ({error})") from None
    except PARSE_FAILURES as error:  # TOMLDecodeError is a ValueError
        raise ScenarioError(f"{path}: not valid TOML ({parse_failure(error)})") from None
    scenario = parse_scenario(data, str(path))
    get_logger(__name__).debug("scenario %s read from %s", scenario.name, path)
    return scenario
