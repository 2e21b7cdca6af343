"""The ``packexplore`` command line.

Every bad input ends in one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import sim
from sim import interrupt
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
    picture = commands.add_parser("picture", help="render a recorded run (.rrd) to a PNG")
    picture.add_argument("recording", type=Path, help="a recording written by packexplore run")
    picture.add_argument("--out", type=Path, default=Path("run.png"), help="PNG to write (default run.png)")

    run = commands.add_parser("run", help="run an exploration episode and record it")
    run.add_argument("scenario", nargs="?", default=None, help="scenario file or name (default: paper-sparse)")
    run.add_argument("--map", dest="map_path", help="map file (ROS map_server YAML, PGM/PNG, HouseExpo JSON), "
                     "overriding [map] path")
    run.add_argument("--robots", type=_positive_int("--robots"), help="N, overriding [pack] count")
    run.add_argument("--rc", type=_positive_float("--rc"), help="R_c, overriding [comm] range")
    run.add_argument("--rs", type=_positive_float("--rs"), help="R_s, overriding [sensing] range")
    run.add_argument("--seed", type=int, help="run seed, overriding [run] seed")
    run.add_argument("--planner", help="planner name, overriding [run] planner (default pack)")
    run.add_argument("--out", type=Path, help="recording path (default logs/<scenario>-seed<S>.rrd)")
    run.add_argument("--summary", type=Path, help="also write the summary JSON here")
    run.add_argument("--no-record", action="store_true", help="do not write a recording")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary table")

    from sim.experiments_cli import add_commands

    add_commands(commands)
    return parser


def _positive(kind: type, flag: str, accepted: str):  # type: ignore[no-untyped-def]
    def parse(text: str) -> object:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected {accepted}") from None
        if value <= 0:
            raise argparse.ArgumentTypeError(f"{flag} {text}: expected {accepted}")
        return value

    return parse


def _positive_int(flag: str):  # type: ignore[no-untyped-def]
    return _positive(int, flag, "an integer >= 1")


def _positive_float(flag: str):  # type: ignore[no-untyped-def]
    return _positive(float, flag, "a number > 0")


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


def _picture(args: argparse.Namespace) -> int:
    import tomllib

    from sim.record import read_recording
    from sim.render import render_run

    if not args.recording.is_file():
        raise UsageError(f"packexplore: recording {str(args.recording)!r}: no such file")
    try:
        run = read_recording(args.recording)
    except (OSError, ValueError, IndexError, KeyError) as error:
        raise UsageError(f"packexplore: recording {str(args.recording)!r}: not a packexplore recording ({error})") from None
    comm_range = tomllib.loads(run.config_toml).get("comm", {}).get("range") if run.config_toml else None
    render_run(run, args.out, comm_range)
    print(f"wrote {args.out}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from sim.run import run_command

    return run_command(args)


COMMANDS = {"check": _check, "map": _map, "picture": _picture, "run": _run}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``packexplore`` console script."""
    # A process started in the background by a non-interactive shell inherits SIGINT
    # as ignored, and ipopt swallows it during a solve; a run must still stop cleanly.
    interrupt.install()
    try:
        args = _build_parser().parse_args(argv)
        handler = COMMANDS.get(args.command) or args.handler
        return handler(args)
    except (UsageError, ScenarioError) as error:
        print(f"packexplore: error: {error}" if not str(error).startswith("packexplore") else error, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("packexplore: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
