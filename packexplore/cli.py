"""The ``packexplore`` command line.

Every bad input ends in one line on stderr and exit status 2, never a traceback. An
output that cannot be written while a command runs (disk full) ends in one line and
exit status 1. SIGINT and SIGTERM end a command cleanly with status 130 and 143.

Only the standard library is imported before :func:`main` has installed the signal
handlers, so a Ctrl-C during the (half-second) start-up is one line, not a traceback.

**Logging.** Every command takes ``-v`` (INFO; ``-vv`` DEBUG) and ``--log-level LEVEL``,
before or after the command's name; the more verbose of the two wins. The default is
WARNING, at which a correct run logs nothing, so a command's output is the same as
without logging. The lines go to stderr above the progress bar. This is the one place
that configures logging (:mod:`core.log`); it is undone when :func:`main` returns.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn, TextIO, TypeVar

import packexplore
from sim import interrupt


class UsageError(Exception):
    """Bad command-line input; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="packexplore", description="Multi-robot exploration as a connected pack.")
    parser.add_argument("--version", action="version", version=f"packexplore {packexplore.__version__}")
    _add_logging_options(parser, suppress=False)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    check = commands.add_parser("check", help="validate a scenario and print its resolved values")
    check.add_argument("scenario", help="scenario file, or the name of one in scenarios/")

    draw = commands.add_parser("map", help="render the ground-truth map with the start positions")
    draw.add_argument("scenario", help="scenario file, or the name of one in scenarios/")
    draw.add_argument("--out", type=Path, default=Path("map.png"),
                      help="picture to write, .png, .pdf or .svg (default map.png)")
    picture = commands.add_parser("picture", help="render a recorded run (.rrd) to a PNG")
    picture.add_argument("recording", type=Path, help="a recording written by packexplore run")
    picture.add_argument("--out", type=Path, default=Path("run.png"),
                         help="picture to write, .png, .pdf or .svg (default run.png)")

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

    from packexplore import results_cli
    from packexplore.experiments_cli import add_commands

    add_commands(commands)
    results_cli.add_commands(commands)
    for command in commands.choices.values():
        _add_logging_options(command, suppress=True)
    return parser


LOG_LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR,
              "critical": logging.CRITICAL}  # fmt: skip
LOG_FORMAT = "%(levelname)s %(name)s: %(message)s"


def _log_level(text: str) -> int:
    level = LOG_LEVELS.get(text.strip().lower())
    if level is None:
        raise argparse.ArgumentTypeError(f"--log-level {text!r}: expected one of {', '.join(LOG_LEVELS)}")
    return level


def _add_logging_options(parser: argparse.ArgumentParser, suppress: bool) -> None:
    # A command's parser copies all its values over the main parser's, defaults too: its
    # defaults are SUPPRESS, so "packexplore -v run" keeps the -v given before the command.
    parser.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS if suppress else 0,
                        help="log what happens: -v INFO, -vv DEBUG (default: warnings only)")
    parser.add_argument("--log-level", type=_log_level, default=argparse.SUPPRESS if suppress else None,
                        metavar="LEVEL", help=f"log at this level: {', '.join(LOG_LEVELS)} (default warning)")


def _chosen_level(args: argparse.Namespace) -> int:
    """WARNING, lowered by each -v, or --log-level; the more verbose of the two."""
    by_count = (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    named: int | None = args.log_level
    return min(by_count, named) if named is not None else by_count


class _LogHandler(logging.StreamHandler[TextIO]):
    """Writes each record to stderr, above a progress bar when one is showing (``tqdm.write``)."""

    def emit(self, record: logging.LogRecord) -> None:
        tqdm_module = sys.modules.get("tqdm")
        if tqdm_module is None:  # no bar can be showing; tqdm is not even imported
            super().emit(record)
            return
        try:
            tqdm_module.tqdm.write(self.format(record), file=self.stream)
        except Exception:
            self.handleError(record)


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
    if setup.footprint_share is not None:
        share = 100 * setup.footprint_share
        print(f"# the footprint gets within R_s of at most {share:.0f} % of the reachable free space")
    return 0


def _map(args: argparse.Namespace) -> int:
    from packexplore.render import PICTURE_SUFFIXES, render_map
    from sim.outputs import check_output, replacing
    from sim.scenario import load_scenario, resolve_path
    from sim.setup import input_files, prepare

    setup = prepare(load_scenario(args.scenario), args.scenario)
    inputs = [resolve_path(args.scenario), *input_files(setup.scenario.world, args.scenario)]
    check_output(args.out, "--out", PICTURE_SUFFIXES, inputs)
    with replacing(args.out) as temporary:
        render_map(setup, temporary, args.out.suffix.lower().lstrip("."))
    print(f"wrote {args.out}")
    return 0


def _picture(args: argparse.Namespace) -> int:
    import tomllib

    import shapely

    from core.comm import COMM_MODELS, DiscModel, RadioParams, make_comm_model
    from packexplore.render import PICTURE_SUFFIXES, render_run
    from sim.outputs import check_output, replacing
    from sim.recording_io import read_recording
    from sim.scenario import parse_failure

    shown = f"recording {str(args.recording)!r}"
    if not args.recording.exists():
        raise UsageError(f"packexplore: {shown}: no such file")
    if not args.recording.is_file():
        raise UsageError(f"packexplore: {shown}: not a regular file; expected a .rrd written by packexplore run")
    check_output(args.out, "--out", PICTURE_SUFFIXES, [args.recording])
    try:
        run = read_recording(args.recording)
        config = tomllib.loads(run.config_toml)
    except (OSError, ValueError, IndexError, KeyError, TypeError, AttributeError, RecursionError) as error:
        # TOMLDecodeError is a ValueError, and a config nested too deep a RecursionError; the others:
        # chunks of an unexpected layout
        raise UsageError(f"packexplore: {shown}: not a readable packexplore recording ({parse_failure(error)})"
                         ) from None  # fmt: skip
    comm = config.get("comm")
    comm_range = comm.get("range") if isinstance(comm, dict) else None
    model = (comm.get("monitor_model") or comm.get("model", DiscModel.name)) if isinstance(comm, dict) else None
    drawn = None  # the links are drawn only for a recording whose comm model is known
    if isinstance(comm_range, int | float) and comm_range > 0 and model in COMM_MODELS:
        assert isinstance(comm, dict)
        radio = {key: comm[key] for key in ("exponent", "wall_loss_db", "thickness_loss_db", "threshold_db")
                 if isinstance(comm.get(key), int | float)}  # fmt: skip
        # the monitored model among the recorded obstacles: the links the monitor saw
        walls = shapely.union_all([shapely.Polygon(outline) for outline in run.obstacles if len(outline) >= 3])
        try:
            drawn = make_comm_model(model, float(comm_range), walls, RadioParams(**radio))
        except (ValueError, ArithmeticError) as error:  # a recording not written by packexplore run
            raise UsageError(f"packexplore: {shown}: its [comm] table cannot be used ({error}); expected the "
                             "resolved scenario packexplore run records") from None  # fmt: skip
    with replacing(args.out) as temporary:
        render_run(run, temporary, drawn, args.out.suffix.lower().lstrip("."))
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
    hard_exit, status = False, 1  # 1 if an exception escapes (a bug: its traceback follows)
    try:
        status = _dispatch(argv)
    except BaseException as error:  # during start-up, before any output is open; a run reports its own
        # The handler raises KeyboardInterrupt, but native code it lands in can turn it into
        # another error: inside an extension's init (numpy's C API import under shapely) it
        # becomes an ImportError. Once a signal has arrived, whatever ends start-up is the signal.
        if not (isinstance(error, KeyboardInterrupt) or interrupt.requested()):
            raise
        status = _interrupted()
        # A KeyboardInterrupt inside an extension's import can leave the interpreter set
        # to kill itself with SIGINT at exit, which would turn 143 into -2.
        hard_exit = True
    else:
        if interrupt.requested() and status not in (0, interrupt.exit_status()):
            # The interrupted error was caught and reported as bad input or a failed output.
            status, hard_exit = _interrupted(), True
    finally:
        interrupt.restore(previous)
        if argv is None:  # the process's own command line: it ends when this returns
            _leave_on_signal(status)
    record = sys.modules.get("sim.record")
    if hard_exit or (record is not None and getattr(record, "writer_failed", bool)()):
        # ...and after a failed recording write rerun's exit hook would wait forever.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


def _leave_on_signal(status: int) -> None:
    """From now until the process exits, a signal ends it at once with ``status``.

    The command's work is done and every output closed; without this a signal during the
    interpreter's teardown (rerun's exit hooks, module cleanup) would kill the process by
    the signal's default action, an exit status of -2 or -15 and no line at all.
    """

    def leave(signum: int, frame: object) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)

    for number in interrupt.SIGNALS:
        signal.signal(number, leave)


def _interrupted() -> int:
    interrupt.hold()  # a pending look at an import, or a second signal, must not cut this line short
    print(f"packexplore: interrupted by {interrupt.signal_name()}", file=sys.stderr)
    return interrupt.exit_status()


def _dispatch(argv: list[str] | None) -> int:
    from core.log import ROOT
    from sim.outputs import OutputError
    from sim.scenario import ScenarioError

    logger = logging.getLogger(ROOT)
    previous_level, handler = logger.level, None
    try:
        args = _build_parser().parse_args(argv)
        handler = _LogHandler(sys.stderr)
        handler.setFormatter(logging.Formatter(LOG_FORMAT))
        logger.addHandler(handler)
        logger.setLevel(_chosen_level(args))
        command = COMMANDS.get(args.command) or args.handler
        return command(args)
    except (UsageError, ScenarioError) as error:
        print(_one_line(error), file=sys.stderr)
        return 2
    except OutputError as error:
        print(_one_line(error), file=sys.stderr)
        return 1
    finally:
        if handler is not None:
            logger.removeHandler(handler)
        logger.setLevel(previous_level)


def _one_line(error: Exception) -> str:
    text = " ".join(str(error).split("\n"))
    return text if text.startswith("packexplore") else f"packexplore: error: {text}"


if __name__ == "__main__":
    raise SystemExit(main())
