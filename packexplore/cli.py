"""The ``packexplore`` command line.

Every bad input ends in one line on stderr and exit status 2, never a traceback. An
output that cannot be written while a command runs (disk full) ends in one line and
exit status 1. SIGINT and SIGTERM end a command cleanly with status 130 and 143.

Only the standard library is imported before :func:`main` has installed the signal
handlers, so a Ctrl-C during the (half-second) start-up is one line, not a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import packexplore
from sim import interrupt


class UsageError(Exception):
    """Bad command-line input; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="packexplore", description="Multi-robot exploration as a connected pack.")
    parser.add_argument("--version", action="version", version=f"packexplore {packexplore.__version__}")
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
    run.add_argument("--seed", type=_seed, help="run seed, overriding [run] seed")
    run.add_argument("--planner", help="planner name, overriding [run] planner (default pack)")
    run.add_argument("--out", type=Path, help="recording path (default logs/<scenario>-seed<S>.rrd)")
    run.add_argument("--summary", type=Path, help="also write the summary JSON here")
    run.add_argument("--no-record", action="store_true", help="do not write a recording")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary table")

    from packexplore.experiments_cli import add_commands

    add_commands(commands)
    return parser


MAX_INT = 2**63 - 1
NumberT = TypeVar("NumberT", int, float)


def _positive(kind: type[NumberT], flag: str, accepted: str) -> Callable[[str], NumberT]:
    def parse(text: str) -> NumberT:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: expected {accepted}") from None
        if not math.isfinite(value) or value <= 0 or (kind is int and value > MAX_INT):
            raise argparse.ArgumentTypeError(f"{flag} {text}: expected {accepted}")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed {text!r}: expected an integer >= 0") from None
    if not 0 <= value <= MAX_INT:
        raise argparse.ArgumentTypeError(f"--seed {text}: expected an integer from 0 to {MAX_INT}")
    return value


def _positive_int(flag: str) -> Callable[[str], int]:
    return _positive(int, flag, "an integer >= 1")


def _positive_float(flag: str) -> Callable[[str], float]:
    return _positive(float, flag, "a finite number > 0")


def _check(args: argparse.Namespace) -> int:
    from sim.scenario import load_scenario
    from sim.setup import prepare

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
    from packexplore.render import render_map
    from sim.outputs import check_output, replacing
    from sim.scenario import load_scenario, resolve_path
    from sim.setup import map_file, prepare

    setup = prepare(load_scenario(args.scenario), args.scenario)
    inputs = [resolve_path(args.scenario)]
    if setup.scenario.world.path is not None:
        inputs.append(map_file(setup.scenario.world, args.scenario))
    check_output(args.out, "--out", (".png",), inputs)
    with replacing(args.out) as temporary:
        render_map(setup, temporary)
    print(f"wrote {args.out}")
    return 0


def _picture(args: argparse.Namespace) -> int:
    import tomllib

    from core.comm import COMM_MODELS, DiscModel, make_comm_model
    from packexplore.render import render_run
    from sim.outputs import check_output, replacing
    from sim.record import read_recording

    shown = f"recording {str(args.recording)!r}"
    if not args.recording.exists():
        raise UsageError(f"packexplore: {shown}: no such file")
    if not args.recording.is_file():
        raise UsageError(f"packexplore: {shown}: not a regular file; expected a .rrd written by packexplore run")
    check_output(args.out, "--out", (".png",), [args.recording])
    try:
        run = read_recording(args.recording)
        config = tomllib.loads(run.config_toml)
    except (OSError, ValueError, IndexError, KeyError, TypeError, AttributeError) as error:
        # TOMLDecodeError is a ValueError; the others: chunks of an unexpected layout
        raise UsageError(f"packexplore: {shown}: not a readable packexplore recording ({error})") from None
    comm = config.get("comm")
    comm_range = comm.get("range") if isinstance(comm, dict) else None
    model = comm.get("model", DiscModel.name) if isinstance(comm, dict) else None
    drawn = None  # the links are drawn only for a recording whose comm model is known
    if isinstance(comm_range, int | float) and comm_range > 0 and model in COMM_MODELS:
        drawn = make_comm_model(model, float(comm_range))
    with replacing(args.out) as temporary:
        render_run(run, temporary, drawn)
    print(f"wrote {args.out}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from packexplore.run import run_command

    return run_command(args)


COMMANDS = {"check": _check, "map": _map, "picture": _picture, "run": _run}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``packexplore`` console script; returns the exit status."""
    # A process started in the background by a non-interactive shell inherits SIGINT
    # as ignored, and ipopt swallows it during a solve; a run must still stop cleanly.
    previous = interrupt.install()
    # rerun's writer logs its own lines when a write fails; packexplore reports every
    # failure itself in one line, so they are off unless RUST_LOG asks for them.
    os.environ.setdefault("RUST_LOG", "off")
    hard_exit = False
    try:
        status = _dispatch(argv)
    except KeyboardInterrupt:  # during start-up, before any output is open; a run reports its own
        print(f"packexplore: interrupted by {interrupt.signal_name()}", file=sys.stderr)
        status = interrupt.exit_status()
        # A KeyboardInterrupt inside an extension's import can leave the interpreter set
        # to kill itself with SIGINT at exit, which would turn 143 into -2.
        hard_exit = True
    finally:
        interrupt.restore(previous)
    record = sys.modules.get("sim.record")
    if hard_exit or (record is not None and getattr(record, "writer_failed", bool)()):
        # ...and after a failed recording write rerun's exit hook would wait forever.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


def _dispatch(argv: list[str] | None) -> int:
    from sim.outputs import OutputError
    from sim.scenario import ScenarioError

    try:
        args = _build_parser().parse_args(argv)
        handler = COMMANDS.get(args.command) or args.handler
        return handler(args)
    except (UsageError, ScenarioError) as error:
        print(_one_line(error), file=sys.stderr)
        return 2
    except OutputError as error:
        print(_one_line(error), file=sys.stderr)
        return 1


def _one_line(error: Exception) -> str:
    text = " ".join(str(error).split("\n"))
    return text if text.startswith("packexplore") else f"packexplore: error: {text}"


if __name__ == "__main__":
    raise SystemExit(main())
