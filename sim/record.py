"""The rerun recording, written while the run goes (``sim/recording_io.py`` reads it back).

This module and its reader are the only ones that import rerun.

The ``.rrd`` file is a file sink, flushed every iteration (the physics steps of an
iteration are sent together, as columns).

**Safety.** The stream goes to ``NAME.partial.rrd`` beside the output, which is renamed
to ``NAME.rrd`` when the sink is closed: at the end of the run, at Ctrl-C or SIGTERM
(every step up to the interrupt), or after a failed write. So an earlier recording at
the same path is replaced only by a complete (closed) one, never overwritten half-way.
A killed run (SIGKILL, power cut) leaves ``NAME.partial.rrd`` holding every iteration
before the current one, readable without a footer. When a write fails (disk full),
rerun's writer has stopped mid-message; :meth:`Recorder.close` cuts the file back to
its size after the last successful flush, so it stays readable up to there, renames
it into place and raises :class:`~sim.outputs.OutputError`. Layout (tests read it back; keep it stable):

=========================== ================================ ==================================================
entity                      when                             what
=========================== ================================ ==================================================
``config``                  static                           ``TextDocument``: the resolved scenario as TOML
``world/obstacles``         static                           ``LineStrips2D``: closed ground-truth outlines
``world/robots``            every physics step (``sim_time`` ``Points2D``: positions, radii, labels ``r0``, ``r1``…
                            duration, ``physics_step`` seq.) in a fixed robot order
``world/links``             every physics step               ``LineStrips2D``: the pairs the monitored comm
                                                             model links (the disc: within R_c), links to
                                                             the base included
``world/base``              every physics step (with a base) ``Points2D``: the base station, label ``base``
``world/base/route``        static (with a base)             ``LineStrips2D``: the base's route
``belief/map``              every iteration (``iteration``)  ``SegmentationImage``: 0 unknown, 1 free,
                                                             2 occupied, 3 frontier (``AnnotationContext``)
``plan/candidates``         every iteration                  ``Points2D`` labelled ``V=…, M=…``
``plan/targets``            every iteration                  ``Points2D``
``plan/paths``              every iteration                  ``LineStrips2D``: one per robot
``plan/trajectories``       every iteration                  ``LineStrips2D``: one per robot, the timed knots
``plan/start_robot``        every iteration                  ``Points2D``: the start robot (Algorithm 1)
``plan/tree``               every iteration                  ``LineStrips2D``: the DFS tree at the targets
``metrics/coverage``        every iteration                  ``Scalars``
``metrics/min_link_margin`` every physics step               ``Scalars``: the pack's link margin in the
                                                             monitored model's unit (the summary's
                                                             ``comm_model.margin_unit``): map units for
                                                             disc and line of sight (R_c - largest MST
                                                             edge), dB for path loss
``metrics/nlp_ms``          every solve                      ``Scalars``
``events``                  as they happen                   ``TextLog``: mode switches, halts, fallbacks,
                                                             scripted events, following the base, end
=========================== ================================ ==================================================

The recording id is derived from the resolved scenario (its TOML), so different runs
never share an id (the viewer would merge them) and the same run always gets the same one; chunks are cut by
row count rather than by wall-clock time, so two runs of the same scenario and seed
give recordings that ``rerun rrd compare`` finds equal once the one wall-clock entity,
``metrics/nlp_ms``, is dropped (``rerun rrd filter --drop-entity /metrics/nlp_ms``).
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from core.types import Edges, Points2D
from planner.belief import BeliefMap
from planner.interface import PackPlan
from sim.outputs import OutputError
from sim.world import World

if TYPE_CHECKING:  # trajopt's package would import casadi
    from trajopt.types import KnotPositions

APPLICATION_ID = "packexplore"
DETERMINISTIC_BATCHING = rr.ChunkBatcherConfig(flush_tick=86400.0, flush_num_bytes=2**40, flush_num_rows=256)
"""Chunks are cut by row count and by the explicit flush after every iteration, never by
wall-clock ticks, so the same run always produces the same chunks."""
FLUSH_TIMEOUT_S = 10.0
"""A flush (one iteration's data, well under a megabyte) that takes longer has failed: rerun's
file writer thread has died (disk full), and without a timeout the flush would wait forever."""
FRONTIER_CLASS = 3
ANNOTATIONS = rr.AnnotationContext(
    [
        (0, "unknown", (40, 40, 48)),
        (1, "free", (200, 200, 190)),
        (2, "occupied", (30, 30, 30)),
        (FRONTIER_CLASS, "frontier", (240, 120, 30)),
    ]
)


TIME_SERIES = (
    ("metrics/coverage", "coverage [fraction]", (0.0, 1.0)),
    ("metrics/min_link_margin", "link margin [comm model's unit; disc: map units]", None),
    ("metrics/nlp_ms", "trajectory solve [ms]", None),
)
"""One time-series view per unit (they share no y axis): entity, view name, fixed y range."""


def blueprint() -> rrb.Blueprint:
    """The default layout: the 2D world beside the time series, the events and the resolved config."""
    series = [rrb.TimeSeriesView(origin=entity, name=name, axis_y=rrb.ScalarAxis(range=span) if span else None)
              for entity, name, span in TIME_SERIES]  # fmt: skip
    texts = rrb.Tabs(rrb.TextLogView(origin="events", name="events"),
                     rrb.TextDocumentView(origin="config", name="config (resolved scenario)"))  # fmt: skip
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="/", contents=["world/**", "belief/**", "plan/**"], name="pack"),
            rrb.Vertical(*series, texts, row_shares=[2, 2, 2, 3]),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """Streams one run to ``path``.

    Args:
        path: the ``.rrd`` file to write; its folder is created. The stream goes to
            :attr:`partial` until :meth:`close` renames it to ``path``.
        run_key: a string naming the run (the resolved scenario); it fixes the recording id.
        radius: robot radius, logged with every position [map units].
    """

    def __init__(self, path: Path, run_key: str, radius: float) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.partial = partial_path(path)
        self.radius = radius
        recording_id = uuid.uuid5(uuid.NAMESPACE_URL, f"packexplore:{run_key}")
        self.stream = rr.RecordingStream(
            APPLICATION_ID, recording_id=recording_id, send_properties=False, batcher_config=DETERMINISTIC_BATCHING
        )
        try:
            self.stream.save(self.partial, default_blueprint=blueprint())
        except (RuntimeError, OSError) as error:
            raise OutputError(f"{self.partial}: cannot be written ({_reason(error, self.partial)})") from None
        self._flushed_bytes = 0
        self.failure: str | None = None
        self.flushed_iteration: int | None = None
        self.labels: list[str] = []
        self._steps: list[tuple[int, float, np.ndarray, np.ndarray, float]] = []
        self._base: list[np.ndarray] = []  # the base's position at each queued step, with a base
        self._iteration = 0
        self._now: tuple[int, float] = (0, 0.0)

    # ---- static ----
    def start(self, config_toml: str, world: World, robots: int) -> None:
        """Log the scenario, the ground-truth outlines and the annotation context."""
        self.labels = [f"r{index}" for index in range(robots)]
        # Every row then carries the same three timelines, so chunks split the same way each run.
        self.stream.set_time("iteration", sequence=0)
        self._stamp()
        self.stream.log("config", rr.TextDocument(config_toml, media_type="text/plain"), static=True)
        outlines = [np.asarray(polygon.exterior.coords) for polygon in world.obstacles]
        self.stream.log("world/obstacles", rr.LineStrips2D(outlines, colors=(90, 90, 90)), static=True)
        self.stream.log("belief", ANNOTATIONS, static=True)

    # ---- every physics step ----
    def add_robot(self) -> None:
        """One more robot from the next step on (a ``robot_join``): the steps queued so far are sent first."""
        self._send_steps()
        self.labels.append(f"r{len(self.labels)}")

    def base_route(self, route: Points2D, loop: bool) -> None:
        """Log the base's route (static)."""
        points = np.asarray(route, dtype=np.float64).reshape(-1, 2)
        points = np.vstack([points, points[:1]]) if loop else points
        self.stream.log("world/base/route", rr.LineStrips2D([points], colors=(200, 120, 0)), static=True)

    def physics_step(
        self, step: int, sim_time: float, positions: Points2D, links: Edges, margin: float,
        base: Points2D | None = None,
    ) -> None:  # fmt: skip
        """Queue the robots, their links and the link margin at one physics step.

        ``base``: ``(2,)`` the base's position, if there is one; a link to it names it as
        robot index N.

        The hot path only copies two small arrays; no rerun archetype and no
        link strip is built. :meth:`flush` (every iteration, and :meth:`close`, so an
        interrupted run keeps every step) sends the queued steps in columns, one
        ``send_columns`` call per entity.
        """
        points = np.array(positions, dtype=np.float64)
        if base is not None:
            self._base.append(np.array(base, dtype=np.float64))
            points = np.vstack([points, self._base[-1][None]])
        self._steps.append((step, sim_time, points, np.array(links, dtype=np.intp), margin))
        self._now = (step, sim_time)

    def _stamp(self) -> None:
        """Put the next per-iteration or event row at the latest physics step."""
        step, sim_time = self._now
        self.stream.set_time("physics_step", sequence=step)
        self.stream.set_time("sim_time", duration=sim_time)

    def _send_steps(self) -> None:
        if not self._steps:
            return
        steps, times, positions, links, margins = zip(*self._steps, strict=True)
        self._steps = []
        count, robots = len(steps), len(self.labels)
        points = np.stack(positions)  # (S, N, 2), or (S, N + 1, 2) with the base last
        link_counts = np.fromiter(map(len, links), np.int64, count)
        # Every step's link strips at once, (E, 2, 2): the numpy fast path of LineStrips2D.
        strips = points[np.repeat(np.arange(count), link_counts)[:, None], np.concatenate(links).reshape(-1, 2)]
        indexes = [
            rr.TimeColumn("physics_step", sequence=np.asarray(steps)),
            rr.TimeColumn("sim_time", duration=np.asarray(times)),
            rr.TimeColumn("iteration", sequence=np.full(count, self._iteration)),
        ]
        self.stream.send_columns(
            "world/robots",
            indexes=indexes,
            columns=rr.Points2D.columns(
                positions=points[:, :robots].reshape(-1, 2), radii=np.full(count * robots, self.radius),
                labels=self.labels * count,
            ).partition(np.full(count, robots)),
        )  # fmt: skip
        self.stream.send_columns(
            "world/links", indexes=indexes, columns=rr.LineStrips2D.columns(strips=strips).partition(link_counts)
        )
        if self._base:
            self.stream.send_columns(
                "world/base", indexes=indexes,
                columns=rr.Points2D.columns(positions=np.stack(self._base), labels=["base"] * count,
                                            colors=[(200, 120, 0)] * count),
            )  # fmt: skip
            self._base = []
        self.stream.send_columns(
            "metrics/min_link_margin", indexes=indexes, columns=rr.Scalars.columns(scalars=np.asarray(margins))
        )

    # ---- every iteration ----
    def iteration(self, iteration: int, belief: BeliefMap, coverage: float) -> None:
        """Log the belief map with its frontier, and the coverage."""
        self._send_steps()
        self._iteration = iteration
        self.stream.set_time("iteration", sequence=iteration)
        self._stamp()
        image = belief.cells.copy()
        image[belief.frontier_mask()] = FRONTIER_CLASS
        self.stream.log("belief/map", rr.SegmentationImage(image, draw_order=-10.0))
        self.stream.log("metrics/coverage", rr.Scalars(coverage))

    def plan(self, plan: PackPlan, trajectory_knots: KnotPositions | None) -> None:
        """Log why the planner chose what it chose: candidates, targets, paths, tree, timing."""
        self._stamp()
        stream = self.stream
        gains = zip(plan.candidate_visibility, plan.candidate_metric, strict=False)
        labels = [f"V={v:.2f}, M={m:.3g}" for v, m in gains]
        stream.log("plan/candidates", rr.Points2D(plan.candidates, radii=0.8, labels=labels, colors=(120, 160, 255)))
        targets = plan.targets
        stream.log("plan/targets", rr.Points2D(targets, radii=1.2, labels=self.labels, colors=(60, 200, 90)))
        stream.log("plan/paths", rr.LineStrips2D(list(plan.paths), colors=(60, 200, 90)))
        edges = np.asarray(plan.tree_edges, dtype=np.int64).reshape(-1, 2)
        # rerun stores float32 strips; its type hint takes an (E, 2, 2) array only as float32.
        tree = targets[edges].astype(np.float32) if len(edges) else np.empty((0, 2, 2), dtype=np.float32)
        stream.log("plan/tree", rr.LineStrips2D(tree, colors=(255, 200, 60)))
        start_robot = plan.start_robot
        if start_robot is not None:
            stream.log("plan/start_robot", rr.Points2D(targets[[start_robot]], radii=3.0, colors=(255, 60, 60)))
        else:
            stream.log("plan/start_robot", rr.Clear(recursive=False))
        if trajectory_knots is not None:
            strips = [trajectory_knots[:, robot, :] for robot in range(trajectory_knots.shape[1])]
            stream.log("plan/trajectories", rr.LineStrips2D(strips, colors=(200, 120, 255)))

    def nlp_ms(self, milliseconds: float) -> None:
        """Log one trajectory solve time."""
        self._stamp()
        self.stream.log("metrics/nlp_ms", rr.Scalars(milliseconds))

    def event(self, text: str, level: str = "INFO") -> None:
        """Log a mode switch, halt, fallback or the end of the run."""
        self._stamp()
        self.stream.log("events", rr.TextLog(text, level=level))

    # ---- lifetime ----
    def flush(self) -> None:
        """Push queued steps and buffered data to the file, so a killed run keeps it.

        Raises:
            OutputError: the file could not be written (disk full); the run should stop.
        """
        if self.failure is not None:
            raise OutputError(self.failure)
        self._send_steps()
        try:
            self.stream.flush(timeout_sec=FLUSH_TIMEOUT_S)  # a dead writer thread makes a flush wait forever
            size = os.path.getsize(self.partial)
        except (RuntimeError, OSError) as error:  # rerun's writer thread died: ENOSPC, EIO
            self.failure = f"{self.path}: recording could not be written ({_reason(error, self.partial)})"
            self.failure += "" if "space" in self.failure else " (rerun's file writer stopped)"
            raise OutputError(self.failure) from None
        self._flushed_bytes = size
        self.flushed_iteration = self._iteration

    def close(self) -> None:
        """Flush, close the file sink and rename the file to :attr:`path`.

        Raises:
            OutputError: a write failed; the file was cut back to the last flush and
                renamed into place all the same.
        """
        global _writer_failed
        try:
            self.flush()
        except OutputError:
            pass
        if self.failure is None:
            try:
                self.stream.disconnect()
            except RuntimeError as error:
                self.failure = f"{self.path}: recording could not be written ({_reason(error, self.partial)})"
                _writer_failed = True
                _dead_streams.append(self.stream)
        else:
            # After a failed write, disconnecting, dropping the stream and rerun's own
            # exit hook would each wait forever on the dead writer thread: keep the
            # stream alive until the process ends with os._exit (packexplore/cli.py).
            _writer_failed = True
            _dead_streams.append(self.stream)
            rr.unregister_shutdown()
        if self.failure is not None:
            with open(self.partial, "r+b") as file:  # drop the half-written message after the last flush
                file.truncate(self._flushed_bytes)
        os.replace(self.partial, self.path)
        if self.failure is not None:
            kept = f"iteration {self.flushed_iteration}" if self.flushed_iteration is not None else "the start"
            raise OutputError(f"{self.failure}; it holds every step up to {kept}")


_writer_failed = False
_dead_streams: list[rr.RecordingStream] = []


def writer_failed() -> bool:
    """Whether a recording's writer died in this process; rerun's threads then block a normal exit.

    The CLI then ends with ``os._exit`` once its message is printed and every file is closed.
    """
    return _writer_failed


def partial_path(path: Path) -> Path:
    """``NAME.partial.rrd``: where a recording to ``NAME.rrd`` streams until it is closed."""
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def _reason(error: Exception, path: Path) -> str:
    """Why the file sink failed: the file system's reason when there is one (rerun's own text is vague)."""
    try:
        usage = os.statvfs(path.parent)
        if usage.f_bavail * usage.f_frsize < 1 << 20:
            return "No space left on device"
    except OSError:
        pass
    return str(error).splitlines()[0] if str(error) else type(error).__name__
