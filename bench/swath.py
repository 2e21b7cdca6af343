"""How fast the pack covers, against the connected-swath bound (issue #11).

    python -m bench swath                          # N = 3, 5, 7 on both paper maps
    python -m bench swath --start-robot max-degree --robots 5
    python -m bench swath --follow dfs             # the paper's Algorithm 3 chaining
    python -m bench swath --planner pack-paper     # the paper's method by name
    python -m bench swath --set union_gain=false   # any [planner] key (TOML values)
    python -m bench swath --seeds 0 1 2            # over map seeds (the paper grid's are 0-4), with sums

Each run goes to 90 % coverage at R_c 35 and prints the iterations, the simulated
seconds, T_conn (``swath_bound_s``, see ``sim/summary.py``) and their ratio. Targets:
paper-sparse N = 3 at 90 % in <= 90 iterations; ratio <= 2.5 for N = 3 and <= 3 for
N = 5; simulated time falling as N grows. Runs are deterministic, so every figure is
exact for the code it ran.
"""

from __future__ import annotations

import argparse
import tomllib

from sim.loop import Episode
from sim.scenario import load_scenario
from sim.setup import prepare


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench swath")
    parser.add_argument("--robots", type=int, nargs="+", default=[3, 5, 7])
    parser.add_argument("--maps", nargs="+", default=["paper-sparse", "paper-dense"])
    parser.add_argument("--start-robot", default=None, help="[planner] start_robot (default: the scenario's)")
    parser.add_argument("--follow", default=None, help="[planner] follow (default: the scenario's)")
    parser.add_argument("--planner", default=None, help="[run] planner (default: the scenario's)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="[planner] keys, TOML values")
    parser.add_argument("--seeds", type=int, nargs="+", default=None,
                        help="map seeds (default: the scenario's own, 1); a seed also seeds the run, as in a sweep")
    args = parser.parse_args(argv)
    planner: dict[str, object] = {}
    for item in args.set:
        planner.update(tomllib.loads(item))
    if args.start_robot is not None:
        planner["start_robot"] = args.start_robot
    if args.follow is not None:
        planner["follow"] = args.follow
    run: dict[str, object] = {"coverage_target": 0.9}
    if args.planner is not None:
        run["planner"] = args.planner
    seeds: list[int | None] = list(args.seeds) if args.seeds else [None]
    seed_column = f"{'seed':>5}" if args.seeds else ""
    print(f"{'map':<14}{'N':>3}{seed_column}{'it 90%':>8}{'sim s':>8}{'T_conn s':>10}{'ratio':>7}{'violations':>12}")
    for name in args.maps:
        for robots in args.robots:
            iterations, seconds = 0, 0.0
            for seed in seeds:
                seeded: dict[str, dict[str, object]] = {} if seed is None else {"map": {"seed": seed}}
                scenario = load_scenario(name).replace(
                    pack={"count": robots}, comm={"range": 35.0}, planner=planner,
                    run=run if seed is None else {**run, "seed": seed}, **seeded,
                )
                summary = Episode(prepare(scenario)).run()
                reached = summary.iterations_to_coverage["0.9"]
                ratio = f"{summary.swath_ratio:.2f}" if summary.swath_ratio is not None else "-"
                seed_cell = f"{seed:>5}" if seed is not None else ""
                print(
                    f"{name:<14}{robots:>3}{seed_cell}{reached if reached is not None else '-':>8}"
                    f"{summary.sim_time:>8.0f}{summary.swath_bound_s:>10.0f}{ratio:>7}"
                    f"{summary.connectivity_violations:>12}",
                    flush=True,
                )
                # a run that never reached 90 % counts with its last iteration (a lower bound)
                iterations += reached if reached is not None else summary.iterations
                seconds += summary.sim_time
            if args.seeds and len(seeds) > 1:
                print(f"{name:<14}{robots:>3}{'sum':>5}{iterations:>8}{seconds:>8.0f}", flush=True)
    return 0
