"""Shared by the base-station and event tests (issue #16): a small empty scenario to vary and a
disturbance hook that watches the network the monitor checks."""

from __future__ import annotations

import numpy as np

from sim.connectivity import bottleneck_edge
from sim.loop import Episode
from sim.physics import Physics
from sim.scenario import Scenario, parse_scenario

SMALL = {"map": {"width": 128, "height": 128, "generator": "empty"}, "pack": {"count": 3},
         "run": {"max_iterations": 8, "coverage_target": 0.99}}  # fmt: skip


def small_scenario(**tables: object) -> Scenario:
    """``SMALL`` with each table's keys replaced by ``tables`` (``events`` as a whole)."""
    data = {key: dict(value) for key, value in SMALL.items()}
    for table, values in tables.items():
        if table == "events":
            data["events"] = values  # type: ignore[assignment]
        else:
            data.setdefault(table, {}).update(values)  # type: ignore[arg-type]
    return parse_scenario(data, "test.toml")


class NetworkProbe:
    """A disturbance hook that only watches: the pack plus the base connected at every step?"""

    def __init__(self, episode: Episode) -> None:
        self.episode = episode
        self.worst = np.inf
        self.steps = 0

    def __call__(self, step: int, physics: Physics) -> None:
        # the hook runs before each step: look at the state the last step left
        episode = self.episode
        sim_time = physics.steps * physics.dt
        vertices = episode.network.vertices(physics.positions, sim_time)
        if physics.base is not None:
            np.testing.assert_allclose(np.asarray(physics.base.position), vertices[-1], atol=1e-9)
        rc = episode.network.comm_range
        self.worst = min(self.worst, rc - bottleneck_edge(vertices))
        self.steps += 1
