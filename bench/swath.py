"""How fast the pack covers, against the connected-swath bound (issue #11).

    python -m bench swath                          # N = 3, 5, 7 on both paper maps
    python -m bench swath --start-robot max-degree --robots 5
    python -m bench swath --follow dfs             # the paper's Algorithm 3 chaining
    python -m bench swath --planner pack-paper     # the paper's method by name
    python -m bench swath --set union_gain=false   # any [planner] key (TOML values)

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
    print(f"{'map':<14}{'N':>3}{'it 90%':>8}{'sim s':>8}{'T_conn s':>10}{'ratio':>7}{'violations':>12}")
    for name in args.maps:
        for robots in args.robots:
            scenario = load_scenario(name).replace(
                pack={"count": robots}, comm={"range": 35.0}, run=run, planner=planner
            )
            summary = Episode(prepare(scenario)).run()
            reached = summary.iterations_to_coverage["0.9"]
            ratio = f"{summary.swath_ratio:.2f}" if summary.swath_ratio is not None else "-"
            print(
                f"{name:<14}{robots:>3}{reached if reached is not None else '-':>8}{summary.sim_time:>8.0f}"
                f"{summary.swath_bound_s:>10.0f}{ratio:>7}{summary.connectivity_violations:>12}",
                flush=True,
            )
    return 0
