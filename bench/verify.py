"""An independent check of a recording: was the network connected at every physics step?

::

    python -m bench verify RUN.rrd [RUN2.rrd ...] [--summary RUN.json]

Issues #15 and #16 promise that a recording can be checked on its own: under each comm
model, against the obstacles in the recording, the pack plus the base connected at every
physics step outside the reported event windows. This module reads only the recording
(``rerun.chunk.RrdReader``): the resolved scenario in ``/config`` (R_c, the comm model and
its parameters, the ``[[events]]``), the outlines in ``/world/obstacles``, the positions in
``/world/robots`` and ``/world/base`` at every physics step, and the fired events in
``/events``. It recomputes every link by brute force with shapely, one segment at a time
against the obstacle polygons, *not* with the project's ``core/comm.py`` or ``core/radio.py``,
so that a bug there cannot hide itself:

- ``disc``: ``|p - q| <= R_c``;
- ``line-of-sight``: also, the segment pq has no piece of positive length inside an obstacle;
- ``path-loss``: ``-10 n log10(|p - q| / R_c) - WAF * w >= threshold``, ``w`` the pieces
  of pq of positive length inside the obstacles (their union);
- ``path-loss-thickness``: the same with ``thickness_loss_db`` times the length of pq inside.

A step is judged as the network stood when it was taken; the events logged at that
step (its ``/events`` line) apply after it, as in the loop. An event whose network is split
then opens a window, which closes at the first later step at which the network is whole
again under the model checked; the steps inside are counted apart. A failed robot leaves
the network after its failure step, a ``comm_range`` event sets R_c after its step, a joined
robot counts once its position is recorded. Each step's robots are also checked against the obstacles: a centre inside
one, and the deepest overlap of a footprint (radius) with one.

With ``--summary`` (the run's summary JSON) the counts under the monitored model are
compared with the summary's ``connectivity_violations`` and ``disconnected_by_event_steps``;
the exit status is 1 when they disagree or the monitored model finds a disconnected step
outside every window, else 0.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun.chunk as rrc
import shapely

MODELS = ("disc", "line-of-sight", "path-loss", "path-loss-thickness")
POSITIVE_LENGTH = 1e-9
"""A piece of a segment inside an obstacle shorter than this is a touch, not a crossing [map units]."""


@dataclass
class Recording:
    """What the checker reads from a ``.rrd``.

    Attributes:
        config: the resolved scenario (``/config``), parsed.
        obstacles: the true obstacles, one polygon per recorded outline.
        steps: ``(S,)`` physics steps, ascending.
        robots: ``(S, N, 2)`` positions; NaN before a robot joined.
        radius: the robots' radius [map units].
        base: ``(S, 2)`` the base's positions, or None without a base.
        events: ``(physics_step, text)`` of every ``event ...`` line of ``/events``.
    """

    config: dict[str, Any]
    obstacles: list[shapely.Polygon]
    steps: np.ndarray
    robots: np.ndarray
    radius: float
    base: np.ndarray | None
    events: list[tuple[int, str]] = field(default_factory=list)


def _rows(batch: Any, names: list[str]) -> list[dict[str, Any]]:
    return batch.select([name for name in names if name in batch.schema.names]).to_pylist()


def read(path: Path) -> Recording:
    """Read the entities the check needs from the recording at ``path``."""
    config_text, outlines, radius = "", [], 0.0
    robots: dict[int, list[list[float]]] = {}
    base: dict[int, list[float]] = {}
    events: list[tuple[int, str]] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a recording cut short has no footer
        for chunk in rrc.RrdReader(path).stream():
            batch, entity = chunk.to_record_batch(), chunk.entity_path
            if entity == "/config":
                config_text = _rows(batch, ["TextDocument:text"])[0]["TextDocument:text"][0]
            elif entity == "/world/obstacles":
                outlines = _rows(batch, ["LineStrips2D:strips"])[0]["LineStrips2D:strips"]
            elif entity == "/world/robots":
                for row in _rows(batch, ["physics_step", "Points2D:positions", "Points2D:radii"]):
                    robots[row["physics_step"]] = row["Points2D:positions"]
                    radius = max([radius, *(row.get("Points2D:radii") or [])])
            elif entity == "/world/base":
                for row in _rows(batch, ["physics_step", "Points2D:positions"]):
                    base[row["physics_step"]] = row["Points2D:positions"][0]
            elif entity == "/events":
                for row in _rows(batch, ["physics_step", "TextLog:text"]):
                    if row["TextLog:text"][0].startswith("event "):
                        events.append((row["physics_step"], row["TextLog:text"][0]))
    steps = np.array(sorted(robots), dtype=np.int64)
    widest = max(len(robots[step]) for step in steps.tolist())
    positions = np.full((len(steps), widest, 2), np.nan)
    for index, step in enumerate(steps.tolist()):
        positions[index, : len(robots[step])] = robots[step]
    polygons = [shapely.Polygon(outline) for outline in outlines if len(outline) >= 3]
    base_positions = np.array([base[step] for step in steps.tolist()], dtype=np.float64) if base else None
    return Recording(tomllib.loads(config_text), polygons, steps, positions, radius, base_positions, sorted(events))


# ---- links, by brute force ----


class Links:
    """Which pairs a model links, judged one segment at a time against the obstacle polygons.

    Args:
        obstacles: the true obstacles.
        comm: the ``[comm]`` table of the recording's config.
    """

    def __init__(self, obstacles: list[shapely.Polygon], comm: dict[str, Any]) -> None:
        self.union = shapely.union_all(obstacles) if obstacles else shapely.Polygon()
        self.exponent = float(comm.get("exponent", 2.5))
        self.wall_loss_db = float(comm.get("wall_loss_db", 20.0))
        self.thickness_loss_db = float(comm.get("thickness_loss_db", 10.0))
        self.threshold_db = float(comm.get("threshold_db", 0.0))
        self._inside: dict[tuple[float, float, float, float], tuple[int, float]] = {}

    def inside(self, p: np.ndarray, q: np.ndarray) -> tuple[int, float]:
        """The pieces of pq of positive length inside the obstacles, and their total length."""
        key = (float(p[0]), float(p[1]), float(q[0]), float(q[1]))
        if key not in self._inside:
            if self.union.is_empty:
                self._inside[key] = (0, 0.0)
            else:
                cut = shapely.LineString([p, q]).intersection(self.union)
                pieces = [piece for piece in shapely.get_parts(cut) if piece.length > POSITIVE_LENGTH]
                self._inside[key] = (len(pieces), float(sum(piece.length for piece in pieces)))
        return self._inside[key]

    def linked(self, model: str, p: np.ndarray, q: np.ndarray, comm_range: float) -> bool:
        """True when ``model`` links p and q at R_c = ``comm_range``."""
        distance = float(np.hypot(*(p - q)))
        if model == "disc":
            return distance <= comm_range
        if model == "line-of-sight":
            return distance <= comm_range and self.inside(p, q)[0] == 0
        free_space = np.inf if distance == 0 else -10 * self.exponent * np.log10(distance / comm_range)
        reach = comm_range * 10 ** (-self.threshold_db / (10 * self.exponent))
        if distance > reach:  # beyond the free-space range: no wall needs looking at
            return False
        walls, length = self.inside(p, q)
        loss = self.wall_loss_db * walls if model == "path-loss" else self.thickness_loss_db * length
        return bool(free_space - loss >= self.threshold_db)


def connected(points: np.ndarray, linked: Any) -> bool:
    """True when the graph of ``(M, 2)`` points with edges ``linked(i, j)`` is connected."""
    count = len(points)
    if count <= 1:
        return True
    reached, frontier = {0}, [0]
    while frontier:
        here = frontier.pop()
        for other in range(count):
            if other not in reached and linked(here, other):
                reached.add(other)
                frontier.append(other)
    return len(reached) == count


# ---- the network over time ----

_EVENT = re.compile(r"^event (\w+)(?: r(\d+)| ([0-9.e+-]+))?")


@dataclass
class Verdict:
    """One model's count over a recording.

    Attributes:
        model: the comm model checked.
        disconnected: steps not connected outside every event window.
        in_windows: steps inside an event window (connected or not).
        split_in_windows: of those, the steps not connected.
        first: the first disconnected step outside every window, or None.
        reconnect_s: per event, seconds from its step to the first connected step (None: never).
        start_connected: whether the recorded start (step 0, before any physics step, not
            counted above: a t = 0 event fires there) is connected.
    """

    model: str
    disconnected: int = 0
    in_windows: int = 0
    split_in_windows: int = 0
    first: int | None = None
    reconnect_s: list[float | None] = field(default_factory=list)
    start_connected: bool | None = None


def _whole(recording: Recording, index: int, failed: set[int], links: Links, model: str, comm_range: float) -> bool:
    """Are the working robots and the base connected at the ``index``-th recorded step?"""
    robots = recording.robots[index]
    keep = [k for k in range(len(robots)) if k not in failed and not np.isnan(robots[k]).any()]
    points = robots[keep]
    if recording.base is not None:
        points = np.vstack([points, recording.base[index]])
    return connected(points, lambda i, j: links.linked(model, points[i], points[j], comm_range))


def check(recording: Recording, model: str) -> Verdict:
    """Count the disconnected steps of ``recording`` under ``model`` (module docstring)."""
    comm = recording.config.get("comm", {})
    dt = float(recording.config.get("run", {}).get("physics_dt", 0.05))
    links = Links(recording.obstacles, comm)
    comm_range = float(comm.get("range", 35.0))
    failed: set[int] = set()
    pending = list(recording.events)
    open_windows: list[tuple[int, int]] = []  # (event index, step it opened)
    verdict = Verdict(model)
    for index, step in enumerate(recording.steps.tolist()):
        # the step is judged as the network stood when the step was taken...
        connected_now = _whole(recording, index, failed, links, model, comm_range)
        if step == 0:  # the start, before any physics step: the monitor counts from step 1 on
            verdict.start_connected = connected_now
        elif open_windows:
            verdict.in_windows += 1
            verdict.split_in_windows += not connected_now
        elif not connected_now:
            verdict.disconnected += 1
            verdict.first = step if verdict.first is None else verdict.first
        if open_windows and connected_now:
            for event, fired in open_windows:
                verdict.reconnect_s[event] = round((step - fired) * dt, 9)
            open_windows = []
        # ...then the events logged at this step change it, and open a window if it splits
        fired_here = False
        while pending and pending[0][0] <= step:
            fired, text = pending.pop(0)
            match = _EVENT.match(text)
            kind = match.group(1) if match else ""
            if kind == "robot_failure" and match and match.group(2):
                failed.add(int(match.group(2)))
            elif kind == "comm_range" and match and match.group(3):
                comm_range = float(match.group(3))
            verdict.reconnect_s.append(None)
            open_windows.append((len(verdict.reconnect_s) - 1, fired))
            fired_here = True
        if fired_here and _whole(recording, index, failed, links, model, comm_range):
            for event, _ in open_windows:
                verdict.reconnect_s[event] = 0.0
            open_windows = []
    return verdict


def obstacle_contacts(recording: Recording) -> tuple[int, float]:
    """Robot-steps with a centre inside an obstacle, and the deepest footprint overlap [map units]."""
    if not recording.obstacles:
        return 0, 0.0
    union = shapely.union_all(recording.obstacles)
    flat = recording.robots.reshape(-1, 2)
    flat = flat[~np.isnan(flat).any(axis=1)]
    unique = np.unique(flat, axis=0)
    points = shapely.points(unique)
    centres = int(shapely.contains(union, points).sum())
    distance = shapely.distance(points, shapely.boundary(union))
    inside = shapely.contains(union, points)
    depth = np.where(inside, recording.radius + distance, recording.radius - distance)
    return centres, float(max(0.0, depth.max())) if len(depth) else 0.0


def main(argv: list[str]) -> int:
    """Check each recording under its monitored model and every other; print one table each."""
    parser = argparse.ArgumentParser(prog="python -m bench verify", description=__doc__.splitlines()[0])
    parser.add_argument("recordings", nargs="+", type=Path)
    parser.add_argument("--summary", type=Path, action="append", default=[],
                        help="the summary JSON of each recording, in the same order")  # fmt: skip
    args = parser.parse_args(argv)
    status = 0
    for index, path in enumerate(args.recordings):
        try:
            recording = read(path)
        except (RuntimeError, ValueError) as error:  # rerun's reader: missing, damaged, not a recording
            message = " ".join(str(error).split())
            print(f"python -m bench verify: error: recording {str(path)!r}: not readable ({message})", file=sys.stderr)
            return 2
        comm = recording.config.get("comm", {})
        monitored = comm.get("monitor_model") or comm.get("model", "disc")
        centres, depth = obstacle_contacts(recording)
        print(f"{path}: {len(recording.steps)} physics steps, {recording.robots.shape[1]} robots"
              f"{' + base' if recording.base is not None else ''}, {len(recording.obstacles)} obstacles, "
              f"{len(recording.events)} events; planned with {comm.get('model', 'disc')}, monitored with "
              f"{monitored}")  # fmt: skip
        print(f"  robots inside an obstacle: {centres} centre-steps; deepest footprint overlap {depth:.3f}")
        verdicts = {model: check(recording, model) for model in MODELS}
        for model, verdict in verdicts.items():
            mark = " (monitored)" if model == monitored else ""
            reconnect = ", ".join("never" if s is None else f"{s:g} s" for s in verdict.reconnect_s) or "-"
            print(f"  {model:20s}{mark:12s} disconnected outside windows: {verdict.disconnected:6d}"
                  f"{'' if verdict.first is None else f' (first at step {verdict.first})'}; in windows: "
                  f"{verdict.in_windows} steps, {verdict.split_in_windows} split; reconnect: {reconnect}; "
                  f"start {'connected' if verdict.start_connected else 'split'}")  # fmt: skip
        mine = verdicts[monitored]
        if mine.disconnected:
            status = 1
        if index < len(args.summary):
            summary = json.loads(args.summary[index].read_text(encoding="utf-8"))
            theirs = (summary.get("connectivity_violations"), summary.get("disconnected_by_event_steps", 0),
                      [event.get("time_to_reconnect_s") for event in summary.get("events", [])])  # fmt: skip
            ours = (mine.disconnected, mine.split_in_windows, mine.reconnect_s)
            agree = theirs[0] == ours[0] and theirs[1] == ours[1] and all(
                (a is None and b is None) or (a is not None and b is not None and abs(a - b) < 1e-6)
                for a, b in zip(theirs[2], ours[2], strict=False)) and len(theirs[2]) == len(ours[2])  # fmt: skip
            print(f"  summary: violations {theirs[0]}, split steps {theirs[1]}, reconnect {theirs[2]} -> "
                  f"{'agrees' if agree else 'DISAGREES'} with the check under {monitored}")  # fmt: skip
            status = status or (0 if agree else 1)
    return status
