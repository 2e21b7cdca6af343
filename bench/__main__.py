"""Dispatch ``python -m bench NAME [ARGS...]`` to ``bench.NAME.main(ARGS)``.

Every benchmark prints medians; compare ratios measured in one run, since
shared machines are noisy.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from typing import NoReturn

os.environ.setdefault("OMP_NUM_THREADS", "1")


def _available() -> list[str]:
    import bench

    return sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if not m.name.startswith("_"))


class _UsageError(Exception):
    """A benchmark's argparse error, as one line."""


def _usage_error(self: argparse.ArgumentParser, message: str) -> NoReturn:
    raise _UsageError(f"{self.prog}: {message}")


def main(argv: list[str]) -> int:
    """Run one benchmark. Bad input (a flag, a scenario, a file) ends in one line and exit 2.

    The benchmarks build their own parsers, so argparse's error (usage text plus a line) is
    turned into one line here. A scenario error names its key; an unreadable file its name; a
    value error (an unparsable list, a damaged file) is shown with its type. Anything else is a
    bug of the benchmark and keeps its traceback.
    """
    from sim.scenario import ScenarioError

    names = _available()
    if not argv or argv[0] not in names:
        print(f"usage: python -m bench NAME [ARGS]; NAME is one of: {', '.join(names)}", file=sys.stderr)
        return 2
    prog = f"python -m bench {argv[0]}"
    argparse.ArgumentParser.error = _usage_error  # this process runs one benchmark, and exits
    try:
        module = importlib.import_module(f"bench.{argv[0]}")
        return int(module.main(argv[1:]) or 0)
    except _UsageError as error:
        print(error, file=sys.stderr)
    except ScenarioError as error:
        print(f"{prog}: error: {_one_line(str(error))}", file=sys.stderr)
    except OSError as error:
        print(f"{prog}: error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
    except (ValueError, KeyError) as error:  # json/toml decode errors are ValueErrors
        print(f"{prog}: error: {type(error).__name__}: {_one_line(str(error))}", file=sys.stderr)
    return 2


def _one_line(text: str) -> str:
    return " ".join(text.split("\n"))


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
