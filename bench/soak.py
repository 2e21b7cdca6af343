"""Random scenarios over every generator: does the pack always finish, safely?

    python -m bench soak                         # 40 scenarios, 1 job
    python -m bench soak --count 300 --seed 7 --jobs 2 --wall-limit 600 --rows soak.jsonl
    python -m bench soak --table soak.jsonl      # the table of the runs so far
    python -m bench soak --count 24 --seed 5 --set sweep=true   # any [planner] keys, TOML values

Each scenario draws a generator (sparse, dense, office, maze), a square map of 256-512
cells, N 2-14 robots, R_c 25-45, R_s 10-25, and map and run seeds, from one
``numpy.random.Generator`` seeded by ``--seed``; draws whose start formation does not
fit the map are redrawn. Every run goes to 90 % coverage or ``--max-iterations``.

Per generator it prints: runs; *stalls* (runs that ended neither at the target nor with
"no reachable frontier": the iteration limit, the wall limit, or every reachable frontier
failed); connectivity violations (physics steps the real pack was split, summed);
*penetrations* (runs in which a robot went deeper into an obstacle than one physics
substep of travel, the bound pymunk allows); the median iterations to 90 %; and the
median swath ratio (sim time to 90 % / T_conn, see ``sim/summary.py``).

A stall is counted whatever the pack was doing when the run ended, so the table also says how
many stalls were *wedged*: their coverage grew by less than ``WEDGE_GROWTH`` over their last
``WEDGE_ITERATIONS`` iterations (the pack stands still), as opposed to a slow run still exploring
when the limit came. Each row keeps ``flat_tail``: the iterations at the end of the run over which
coverage grew by less than ``WEDGE_GROWTH``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

GENERATORS = ("sparse", "dense", "office", "maze")
COVERAGE = 0.9
WEDGE_GROWTH = 0.01
"""Coverage growth below which a stretch of iterations counts as standing still [fraction]."""
WEDGE_ITERATIONS = 100
"""A stall whose last this many iterations stood still is wedged [iterations]."""


def draw(rng: np.random.Generator) -> dict[str, Any]:
    """One random scenario's settings."""
    size = int(rng.integers(256, 513))
    return {
        "generator": str(rng.choice(GENERATORS)),
        "size": size,
        "map_seed": int(rng.integers(0, 10_000)),
        "robots": int(rng.integers(2, 15)),
        "rc": float(rng.integers(25, 46)),
        "rs": float(rng.integers(10, 26)),
        "seed": int(rng.integers(0, 10_000)),
    }


def _scenario(settings: dict[str, Any], max_iterations: int, planner: dict[str, Any] | None = None):
    from sim.scenario import load_scenario

    size = settings["size"]
    return load_scenario(None).replace(
        planner=planner or {},
        map={"generator": settings["generator"], "width": size, "height": size, "seed": settings["map_seed"]},
        pack={"count": settings["robots"]},
        comm={"range": settings["rc"]},
        sensing={"range": settings["rs"]},
        run={"seed": settings["seed"], "coverage_target": COVERAGE, "max_iterations": max_iterations},
    )


def _valid(settings: dict[str, Any], max_iterations: int) -> bool:
    from sim.scenario import ScenarioError
    from sim.setup import prepare

    try:
        prepare(_scenario(settings, max_iterations))
    except (ScenarioError, ValueError):
        return False
    return True


class _WallLimit(Exception):
    pass


def run_one(task: tuple[dict[str, Any], int, float]) -> dict[str, Any]:
    """Run one scenario; return its row (never raises)."""
    from sim.loop import Episode, Progress
    from sim.setup import prepare

    settings, max_iterations, wall_limit, planner = task
    row: dict[str, Any] = {**settings}
    try:
        setup = prepare(_scenario(settings, max_iterations, planner))
        deepest = [np.inf]
        radius, scenario = setup.scenario.pack.radius, setup.scenario
        bound = scenario.pack.max_speed * scenario.run.physics_dt / scenario.run.physics_substeps

        def probe(step: int, physics) -> None:
            if step % 5 == 0:
                deepest[0] = min(deepest[0], float(setup.world.clearance(physics.positions).min()))

        began = time.perf_counter()
        coverages: list[float] = []

        def note(progress: Progress) -> None:
            coverages.append(progress.coverage)
            if time.perf_counter() - began > wall_limit:
                raise _WallLimit

        episode = Episode(setup, on_progress=note, disturbance=probe)
        try:
            summary = episode.run()
            termination = summary.termination
        except _WallLimit:
            summary, termination = episode.summary, "wall limit"
        row.update(
            termination=termination,
            iterations=summary.iterations,
            to_90=summary.iterations_to_coverage["0.9"],
            coverage=summary.coverage_final,
            violations=summary.connectivity_violations,
            penetration=bool(deepest[0] < radius - bound - 0.06),
            swath_ratio=summary.swath_ratio,
            flat_tail=flat_tail(coverages),
            wall_s=time.perf_counter() - began,
        )
    except Exception as error:  # a crash is a result too
        row.update(termination=f"error: {type(error).__name__}: {error}", iterations=None, to_90=None,
                   coverage=None, violations=0, penetration=False, swath_ratio=None, flat_tail=None,
                   wall_s=None)  # fmt: skip
    return row


def flat_tail(coverages: list[float]) -> int:
    """How many iterations at the end of ``coverages`` (one per iteration) coverage grew by less
    than ``WEDGE_GROWTH`` over."""
    if not coverages:
        return 0
    last, count = coverages[-1], 0
    for value in reversed(coverages[:-1]):
        if last - value >= WEDGE_GROWTH:
            break
        count += 1
    return count


def _stall(row: dict[str, Any]) -> bool:
    return row["termination"] not in ("coverage target reached", "no reachable frontier")


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.1f}" if values else "-"


def table(rows: list[dict[str, Any]]) -> str:
    """The per-generator table."""
    lines = [f"{'generator':<10}{'runs':>6}{'stalls':>8}{'wedged':>8}{'violations':>12}{'penetrations':>14}"
             f"{'median it 90%':>15}{'median swath':>14}"]  # fmt: skip
    for generator in (*GENERATORS, "all"):
        group = [r for r in rows if generator in ("all", r["generator"])]
        if not group:
            continue
        stalls = [r for r in group if _stall(r)]
        # rows written before flat_tail was kept do not say
        known = all("flat_tail" in r for r in stalls)
        wedged = sum((r["flat_tail"] or 0) >= WEDGE_ITERATIONS for r in stalls) if known else "-"
        lines.append(
            f"{generator:<10}{len(group):>6}{len(stalls):>8}{wedged:>8}{sum(r['violations'] for r in group):>12}"
            f"{sum(r['penetration'] for r in group):>14}"
            f"{_median([r['to_90'] for r in group if r['to_90'] is not None]):>15}"
            f"{_median([r['swath_ratio'] for r in group if r['swath_ratio'] is not None]):>14}"
        )
    return "\n".join(lines)


def _planner_keys(items: list[str]) -> dict[str, Any] | str:
    """The ``--set`` items as ``[planner]`` keys, checked once (a bad one would make every draw
    invalid and the redraw loop endless), or the one line saying what is wrong."""
    import tomllib

    from sim.scenario import ScenarioError, load_scenario

    planner: dict[str, Any] = {}
    for item in items:
        try:
            planner.update(tomllib.loads(item))
        except tomllib.TOMLDecodeError:
            return f"--set {item!r}: expected KEY=VALUE with a TOML value, e.g. sweep=true"
    try:
        load_scenario(None).replace(planner=planner)
    except (ScenarioError, ValueError) as error:
        return f"--set: {error}"
    return planner


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench soak", description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=40, help="scenarios to run (default 40)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scenario draws (default 0)")
    parser.add_argument("--jobs", type=int, default=1, help="parallel runs (default 1)")
    parser.add_argument("--wall-limit", type=float, default=600.0, help="wall seconds per run (default 600)")
    parser.add_argument("--max-iterations", type=int, default=300, help="iteration limit per run (default 300)")
    parser.add_argument("--rows", type=Path, help="also write each run's row to this JSON-lines file (new file)")
    parser.add_argument("--table", type=Path, help="only print the table of a --rows file")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="[planner] keys, TOML values")
    args = parser.parse_args(argv)
    planner = _planner_keys(args.set)
    if isinstance(planner, str):
        print(f"python -m bench soak: error: {planner}", file=sys.stderr)
        return 2
    if args.table is not None:
        rows = []
        for number, line in enumerate(args.table.read_text(encoding="utf-8").splitlines(), start=1):
            try:
                rows.append(json.loads(line)) if line else None
            except ValueError:
                raise ValueError(f"--table {args.table}: line {number}: not a JSON row of --rows") from None
        print(table(rows))
        return 0
    if args.rows is not None and args.rows.exists():
        print(f"python -m bench soak: error: --rows {args.rows}: already exists; give a new file", file=sys.stderr)
        return 2
    if args.count < 1 or args.jobs < 1 or args.wall_limit <= 0 or args.max_iterations < 1:
        print(f"python -m bench soak: error: --count {args.count}, --jobs {args.jobs}, --max-iterations "
              f"{args.max_iterations}, --wall-limit {args.wall_limit:g}: expected integers >= 1 and a limit > 0",
              file=sys.stderr)  # fmt: skip
        return 2
    rng = np.random.default_rng(args.seed)
    tasks = []
    while len(tasks) < args.count:
        settings = draw(rng)
        if _valid(settings, args.max_iterations):
            tasks.append((settings, args.max_iterations, args.wall_limit, planner))
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(run_one, tasks):
            rows.append(row)
            if args.rows is not None:
                with args.rows.open("a", encoding="utf-8") as out:
                    out.write(json.dumps(row) + "\n")
            print(
                f"[{len(rows)}/{args.count}] {row['generator']} {row['size']} map seed {row['map_seed']} "
                f"N={row['robots']} Rc={row['rc']:g} Rs={row['rs']:g} seed {row['seed']}: {row['termination']}, "
                f"it {row['iterations']}, 90% at {row['to_90']}, coverage {row['coverage'] or 0:.3f}, "
                f"violations {row['violations']}, swath {row['swath_ratio'] or float('nan'):.2f}, "
                f"wall {row['wall_s'] or 0:.0f} s",
                flush=True,
            )
    print()
    print(table(rows))
    return 0
