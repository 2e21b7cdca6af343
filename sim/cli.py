"""The ``packexplore`` command line.

Every bad input ends in one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import sim
from sim.scenario import ScenarioError, load_scenario
from sim.setup import prepare


class UsageError(Exception):
    """Bad command-line input; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="packexplore", description="Multi-robot exploration as a connected pack.")
    parser.add_argument("--version", action="version", version=f"packexplore {sim.__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    check = commands.add_parser("check", help="validate a scenario and print its resolved values")
    check.add_argument("scenario", help="scenario file, or the name of one in scenarios/")

    draw = commands.add_parser("map", help="render the ground-truth map with the start positions")
    draw.add_argument("scenario", help="scenario file, or the name of one in scenarios/")
    draw.add_argument("--out", type=Path, default=Path("map.png"), help="PNG to write (default map.png)")
    return parser


def _check(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    setup = prepare(scenario, args.scenario)
    print(scenario.to_toml(), end="")
    print(f"# world: {len(setup.world.obstacles)} obstacles; start positions:")
    for index, (x, y) in enumerate(setup.starts):
        print(f"#   r{index}: ({x:.2f}, {y:.2f})")
    for region in setup.unreachable:
        print(f"# unreachable free pocket (excluded from coverage): {region}")
    return 0


def _map(args: argparse.Namespace) -> int:
    from sim.render import render_map

    setup = prepare(load_scenario(args.scenario), args.scenario)
    render_map(setup, args.out)
    print(f"wrote {args.out}")
    return 0


COMMANDS = {"check": _check, "map": _map}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``packexplore`` console script."""
    try:
        args = _build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, ScenarioError) as error:
        print(f"packexplore: error: {error}" if not str(error).startswith("packexplore") else error, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("packexplore: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
