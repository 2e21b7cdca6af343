"""Scripted events in a running episode, and the rebuilds they cause.

The :class:`Faults` part of :class:`sim.loop.Episode` applies each scripted event
(``sim/events.py``) when it falls due: a robot fails (its wreck becomes an obstacle in the
belief), joins, R_c changes, the base stops or resumes. A change to the pack or to R_c
rebuilds the ranges and margins (``planner.spec.physical_margins``) and the planner; every
event opens a reconnect window (``sim/network.py``) and says so in the event log.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from core.comm import make_comm_model
from core.types import Points2D
from planner.interface import make_planner
from planner.spec import PackSpec, Ranges, physical_margins
from sim.connectivity import bottleneck_edge
from sim.events import EventConfig
from sim.joins import join_spot
from sim.network import Window, mark_wreck
from sim.scenario import ScenarioError
from sim.validate import halt_slack

if TYPE_CHECKING:
    from sim.loop import Episode

__all__ = ["Faults"]


class Faults:
    """Applies the scripted events of one episode.

    Args:
        episode: the episode the events happen in.
        seed: the episode's seed; a rebuilt planner is seeded from it and the rebuild count.

    Attributes:
        rebuilds: planners rebuilt so far in this episode.
    """

    def __init__(self, episode: Episode, seed: int) -> None:
        self.episode = episode
        self.seed = seed
        self.rebuilds = 0

    def fire(self, event: EventConfig, sim_time: float) -> None:
        """Apply one scripted event, open its reconnect window, and say so in the event log."""
        ep = self.episode
        network = ep.network
        if event.kind == "robot_failure":
            assert event.robot is not None
            network.working[event.robot] = False
            mark_wreck(ep.belief, ep.physics.positions[event.robot], ep.scenario.pack.radius)
        elif event.kind == "comm_range":
            assert event.range is not None
            network.comm_range = event.range
        elif event.kind == "robot_join":
            assert event.position is not None
            self.join(self.join_position(event, sim_time))
        elif event.kind == "base_stop" and network.clock is not None:
            network.clock.stop(sim_time)
        elif event.kind == "base_resume" and network.clock is not None:
            network.clock.resume(sim_time)
        if event.kind in ("robot_failure", "comm_range", "robot_join"):
            self.rebuild_ranges(network.comm_range)
            self.rebuild_planner()
        vertices = network.vertices(ep.physics.positions, sim_time)
        whole = ep.monitor.model.margin_of(bottleneck_edge(vertices, ep.monitor.model.pair_costs(vertices))) >= 0
        network.windows.append(Window(event.label, sim_time, sim_time if whole else None))
        state = "the network holds" if whole else "the network is split; reconnecting"
        ep.log_event(f"event {event.label}: {state}", "INFO" if whole else "WARN")

    def join_position(self, event: EventConfig, sim_time: float) -> Points2D:
        """Where ``event``'s robot appears: its position, or the nearest clear point when a robot
        stands there (``sim/joins.py``); the event log says so, and when it is out of range."""
        ep = self.episode
        assert event.position is not None
        world, pack = ep.setup.world, ep.scenario.pack
        try:
            spot, why = join_spot(event.position, ep.physics.positions, world.obstacle_union, world.width,
                                  world.height, pack.radius, ep.ranges.inflation, ep.ranges.min_separation,
                                  ep.network.comm_range)  # fmt: skip
        except ValueError as error:
            raise ScenarioError(f"[[events]] {event.label} at t = {sim_time:g} s: {error}") from None
        if why is not None:
            ep.log_event(f"event {event.label}: {why}; it joins at ({spot[0]:.4g}, {spot[1]:.4g})", "WARN")
        others = ep.network.vertices(ep.physics.positions, sim_time)
        gap = float(np.linalg.norm(others - spot, axis=1).min(initial=np.inf))
        if gap > ep.network.comm_range:
            ep.log_event(f"event {event.label}: it joins {gap:.3g} from the nearest robot or base, beyond R_c = "
                         f"{ep.network.comm_range:g}; the pack reconnects it", "WARN")  # fmt: skip
        return spot

    def join(self, position: Points2D) -> None:
        """A new robot at ``position``: a body in the physics, a working radio, a row in the summary
        and the recording. If it stands out of range of the pack, its window stays open until
        the reconnect move brings it in."""
        ep = self.episode
        ep.physics.add_robot(position)
        ep.network.working = np.append(ep.network.working, True)
        ep.travelled = np.append(ep.travelled, 0.0)
        ep.metrics.add_robot()
        if ep.recorder is not None:
            ep.recorder.add_robot()

    def rebuild_ranges(self, comm_range: float) -> None:
        """R_c is now ``comm_range``: the comm models, the margins and the ranges anew."""
        ep = self.episode
        scenario, pack = ep.scenario, ep.scenario.pack
        spec = PackSpec(comm_range, scenario.sensing.range, pack.radius, scenario.comm.model)
        try:
            ep.planner_config = physical_margins(scenario.planner, spec, halt_slack(scenario))
        except ValueError as error:
            raise ScenarioError(f"[[events]] comm_range = {comm_range:g}: {error}") from None
        ep.spec = spec
        ep.ranges = Ranges.of(ep.planner_config, spec)
        ep.comm_model = make_comm_model(scenario.comm.monitored, comm_range, ep.setup.world.obstacle_union,
                                        scenario.comm.radio)  # fmt: skip
        if hasattr(ep, "monitor"):
            ep.monitor.model = ep.comm_model

    def rebuild_planner(self) -> None:
        """A new radio range or a smaller pack: the planner starts afresh (its memory is of a
        pack that no longer exists), seeded from the run seed and the number of rebuilds so
        that a run stays deterministic."""
        ep = self.episode
        self.rebuilds += 1
        rng = np.random.default_rng([self.seed, self.rebuilds])
        ep.planner = make_planner(ep.planner_name, ep.planner_config, ep.spec, rng)
        ep.tracker.previous_motion = None

