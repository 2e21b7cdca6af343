"""The pack under each comm model, and the disc's plans judged by wall-aware radios (issue 15).

    python -m bench radio                       # office, maze (200 x 200) and paper-dense
    python -m bench radio --maps office-line-of-sight --jobs 1

Each map runs to 90 % coverage (``[run] max_iterations`` of its scenario) planned and
monitored with every model in ``COMM_MODELS``, and planned with the disc but monitored
with each wall-aware model (``[comm] monitor_model``): how often a disc plan breaks real
links. Prints, per run, the iterations to 90 %, the physics steps at which the pack was
split under the monitored model (and their share of all steps), and the smallest link
margin in the monitored model's unit. Runs are deterministic, so the figures are exact
for the code that ran them (the wall seconds are not).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from core.comm import COMM_MODELS, DiscModel
from sim.loop import Episode
from sim.scenario import Scenario, load_scenario
from sim.setup import prepare

MAZE = {"generator": "maze", "width": 200, "height": 200, "seed": 7}
"""A maze of the office scenario's size (no maze scenario ships)."""


def _scenarios(name: str) -> Scenario:
    if name == "maze":
        return load_scenario("office-line-of-sight").replace(map=MAZE, comm={"model": "disc"})
    return load_scenario(name).replace(comm={"model": "disc"})


def _run(job: tuple[str, str, str]) -> tuple[str, str, str, dict[str, object], float]:
    name, model, monitor = job
    scenario = _scenarios(name).replace(comm={"model": model, "monitor_model": monitor},
                                        run={"coverage_target": 0.9})  # fmt: skip
    began = time.perf_counter()
    summary = Episode(prepare(scenario, name)).run()
    steps = round(summary.sim_time / scenario.run.physics_dt) + 1
    result = {"it": summary.iterations_to_coverage["0.9"], "violations": summary.connectivity_violations,
              "steps": steps, "margin": summary.min_link_margin, "unit": summary.comm_model["margin_unit"],
              "end": summary.termination}  # fmt: skip
    return name, model, monitor, result, time.perf_counter() - began


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench radio")
    parser.add_argument("--maps", nargs="+", default=["office-line-of-sight", "maze", "paper-dense"])
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (processes)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        raise ValueError(f"--jobs {args.jobs}: expected an integer >= 1")
    wall_aware = [name for name in sorted(COMM_MODELS) if name != DiscModel.name]
    jobs = [(name, model, model) for name in args.maps for model in sorted(COMM_MODELS)]
    jobs += [(name, DiscModel.name, monitor) for name in args.maps for monitor in wall_aware]
    print(f"{'map':<22}{'planned':<21}{'monitored':<21}{'it 90%':>7}{'violations':>18}{'min margin':>18}  end")
    with ProcessPoolExecutor(args.jobs) as pool:
        for name, model, monitor, r, _wall in pool.map(_run, jobs):
            share = f"{r['violations']} ({100 * r['violations'] / r['steps']:.1f} %)"  # type: ignore[operator]
            margin = f"{r['margin']:.2f} {r['unit']}"
            it = "-" if r["it"] is None else str(r["it"])
            print(f"{name:<22}{model:<21}{monitor:<21}{it:>7}{share:>18}{margin:>18}  {r['end']}", flush=True)
    return 0
