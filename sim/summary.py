"""The run summary: a stable, documented JSON record of one episode.

Fields (``packexplore run --summary PATH.json``; sweeps write one row of these):

=============================== ==============================================================
``scenario``, ``planner``       scenario name, planner name
``robots``, ``rc``, ``rs``      N, R_c, R_s [map units]
``robot_radius``, ``seed``      [map units]; the run seed
``iterations``                  planning rounds executed
``iterations_to_coverage``      ``{"0.5", "0.8", "0.9", "0.99"}`` -> first iteration at which
                                coverage reached that level, or null
``coverage_final``              coverage at the end (definition in ``sim/coverage.py``)
``sim_time``                    simulated seconds [s]
``path_length_total``           summed robot travel [map units]; ``path_length_per_robot`` a list
``connectivity_violations``     physics steps at which the real positions were not connected
                                under the monitored comm model (``comm_model.monitor``)
``disconnected_by_event_steps`` physics steps at which a scripted event had split the network
                                and it had not rejoined yet (only with ``[[events]]``)
``events``                      one ``{"event", "at_s", "time_to_reconnect_s"}`` per scripted event:
                                seconds until the network was whole again (0: it held;
                                null: never) (only with ``[[events]]``)
``min_link_margin``             smallest pack link margin over all steps, in
                                ``comm_model.margin_unit`` (the disc's: ``R_c -`` largest MST
                                edge [map units]; path loss: dB)
``comm_model``                  ``name`` (planned with), ``monitor`` (judged by), ``margin_unit``,
                                and for the path-loss models ``exponent``, ``wall_loss_db``,
                                ``thickness_loss_db``, ``threshold_db``
``collisions``                  robot-obstacle contacts begun (pymunk collision ``begin``)
``halts``                       times the execution guard stopped the pack
``nlp``                         ``solves``, ``failures``, ``fallbacks``, ``median_ms``
``swath_bound_s``               T_conn = 0.9 A_reach / (((N - 1) R_c + 2 R_s) v_max): the time to sweep
                                90 % of the reachable free area with the widest line a connected
                                pack can hold [s]
``swath_ratio``                 simulated seconds to 90 % coverage / ``swath_bound_s``, or null
``t90_s``, ``t_total_s``        simulated seconds to 90 % coverage, and to the coverage target
                                (null when the run ended otherwise) [s]
``path_length_90``              summed robot travel until 90 % coverage, or null [map units]
``coverage_per_robot``          each robot's own share: the reachable free cells its scans explored
                                / all reachable free cells (a list, robot order)
``overlap_ratio``               sum of the per-robot explored counts / the team's explored count - 1
                                (Explore-Bench; 0: no cell seen twice; N - 1: all saw the same)
``coverage_std``                population standard deviation of ``coverage_per_robot``
                                (definitions and source: ``sim/metrics.py``)
``wall_s``                      wall-clock seconds of the episode
``termination``                 ``coverage target reached`` | ``no reachable frontier`` (none is
                                reachable by a robot's footprint) | ``every reachable frontier
                                failed`` | ``max iterations`` | ``interrupted`` | ``recording failed``
                                | ``the pack cannot keep up with the base: ...`` (a ``[base]`` the pack
                                cannot keep up with; the run ends before the link breaks)
=============================== ==============================================================

``wall_s`` and ``nlp.median_ms`` are measurements of this machine; everything else is
a deterministic function of the scenario and seed.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

COVERAGE_LEVELS = ("0.5", "0.8", "0.9", "0.99")
SWATH_LEVEL = 0.9
"""The coverage level of the swath bound and ratio."""


def swath_bound(reachable_cells: int, robots: int, comm_range: float, sensing_range: float, max_speed: float) -> float:
    """T_conn [s]: ``SWATH_LEVEL`` of the reachable area [cells] swept by a line of width
    (N - 1) R_c + 2 R_s [map units] at ``max_speed`` [map units/s] (issue #11's bound)."""
    return SWATH_LEVEL * reachable_cells / (((robots - 1) * comm_range + 2 * sensing_range) * max_speed)


PATH_LOSS_PARAMETERS = ("exponent", "wall_loss_db", "thickness_loss_db", "threshold_db")


def comm_summary(model: str, monitor: str, margin_unit: str, radio: Any) -> dict[str, Any]:
    """The summary's ``comm_model``: the model planned with and the one judged by, the margin's
    unit, and the path-loss parameters when either model uses them (``radio``: ``core.comm.RadioParams``)."""
    data: dict[str, Any] = {"name": model, "monitor": monitor, "margin_unit": margin_unit}
    if model.startswith("path-loss") or monitor.startswith("path-loss"):
        data.update({name: getattr(radio, name) for name in PATH_LOSS_PARAMETERS})
    return data


TIMING_FIELDS = ("wall_s",)
OPTIONAL_FIELDS = ("disconnected_by_event_steps", "events")
"""Fields left out of a summary without scripted events, so an unchanged scenario keeps its summary."""


@dataclass
class NlpStats:
    """Trajectory-solve counters."""

    solves: int = 0
    failures: int = 0
    fallbacks: int = 0
    median_ms: float | None = None


@dataclass
class Summary:
    """One episode's outcome; see the module docstring for the meaning of each field."""

    scenario: str
    planner: str
    robots: int
    rc: float
    rs: float
    robot_radius: float
    seed: int
    iterations: int = 0
    iterations_to_coverage: dict[str, int | None] = field(default_factory=lambda: dict.fromkeys(COVERAGE_LEVELS))
    coverage_final: float = 0.0
    sim_time: float = 0.0
    path_length_total: float = 0.0
    path_length_per_robot: list[float] = field(default_factory=list)
    connectivity_violations: int = 0
    min_link_margin: float | None = None
    collisions: int = 0
    halts: int = 0
    nlp: NlpStats = field(default_factory=NlpStats)
    comm_model: dict[str, Any] = field(default_factory=dict)
    swath_bound_s: float = 0.0
    swath_ratio: float | None = None
    t90_s: float | None = None
    t_total_s: float | None = None
    path_length_90: float | None = None
    coverage_per_robot: list[float] = field(default_factory=list)
    overlap_ratio: float | None = None
    coverage_std: float | None = None
    wall_s: float = 0.0
    termination: str = ""
    disconnected_by_event_steps: int | None = None
    events: list[dict[str, Any]] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data (the scripted events' fields only when the scenario has events)."""
        data = asdict(self)
        for key in OPTIONAL_FIELDS:
            if data[key] is None:
                del data[key]
        return data

    def deterministic(self) -> dict[str, Any]:
        """The fields that depend only on the scenario and seed (no wall-clock timings)."""
        data = self.to_dict()
        for key in TIMING_FIELDS:
            data.pop(key)
        data["nlp"].pop("median_ms")
        return data

    def write(self, path: Path) -> None:
        """Write the summary as indented JSON, whole (a temporary file renamed into place)."""
        from sim.outputs import write_text

        write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")
