"""The rerun recording: its layout, read back, and equal across identical runs."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from sim.connectivity import bottleneck_edge
from sim.loop import Episode
from sim.record import Recorder
from sim.scenario import load_scenario, parse_scenario
from sim.setup import prepare

from .rrd import entity_rows, robot_positions, rrd


def _record(path, iterations: int = 10, **tables):
    scenario = load_scenario("paper-sparse").replace(run={"max_iterations": iterations}, **tables)
    setup = prepare(scenario)
    recorder = Recorder(path, f"{scenario.name}:{scenario.run.seed}", scenario.pack.radius)
    episode = Episode(setup, recorder)
    summary = episode.run()
    recorder.close()
    return scenario, episode, summary


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    scenario, episode, summary = _record(path)
    return path, scenario, episode, summary


def test_every_physics_step_is_logged_and_connected_under_rc(recorded):
    path, scenario, episode, _ = recorded
    positions = robot_positions(path)
    assert sorted(positions) == list(range(episode.physics.steps + 1))
    for step, at in positions.items():
        assert at.shape == (scenario.pack.count, 2)
        assert bottleneck_edge(at) <= scenario.comm.range + 1e-3, step  # float32 in the file


def test_robot_labels_and_order_are_fixed(recorded):
    path, scenario, _, _ = recorded
    labels = {tuple(row["Points2D:labels"]) for row in entity_rows(path, "/world/robots")}
    assert labels == {tuple(f"r{i}" for i in range(scenario.pack.count))}


def test_config_is_the_resolved_scenario(recorded):
    path, scenario, _, _ = recorded
    (row,) = entity_rows(path, "/config")
    (text,) = row["TextDocument:text"]
    assert parse_scenario(tomllib.loads(text)) == scenario


def test_static_world_and_per_iteration_entities_are_present(recorded):
    path, _, _, summary = recorded
    assert len(entity_rows(path, "/world/obstacles")) == 1
    belief = entity_rows(path, "/belief/map")
    assert len(belief) == summary.iterations + 1
    for entity in ("/plan/candidates", "/plan/targets", "/plan/paths", "/plan/trajectories", "/plan/tree"):
        assert len(entity_rows(path, entity)) == summary.nlp.solves, entity
    assert len(entity_rows(path, "/metrics/coverage")) == summary.iterations + 1
    assert entity_rows(path, "/events")


def test_file_verifies(recorded):
    result = rrd("verify", str(recorded[0]))
    assert result.returncode == 0, result.stderr


def test_same_seed_gives_recordings_rerun_finds_equal(tmp_path, recorded):
    first = recorded[0]
    second = tmp_path / "again.rrd"
    _, _, summary = _record(second)
    assert summary.deterministic() == recorded[3].deterministic()

    def filtered(source, *drop):
        # nlp_ms is a wall-clock measurement; it is the only entity that may differ.
        out = tmp_path / f"{source.stem}-without-{len(drop)}.rrd"
        dropped = [arg for entity in ("/metrics/nlp_ms", *drop) for arg in ("--drop-entity", entity)]
        assert rrd("filter", *dropped, "-o", str(out), str(source)).returncode == 0
        return out

    result = rrd("compare", "--unordered", str(filtered(first)), str(filtered(second)))
    assert result.returncode == 0, result.stdout + result.stderr
    # ...and the comparison is not blind: the same 10 iterations on the map of another
    # seed differ, and not only in the resolved scenario (/config).
    other = tmp_path / "other.rrd"
    _, _, other_summary = _record(other, map={"seed": 2})
    assert other_summary.iterations == summary.iterations
    result = rrd("compare", "--unordered", str(filtered(first, "/config")), str(filtered(other, "/config")))
    assert result.returncode != 0
    assert np.isfinite(summary.min_link_margin)


def test_read_recording_gives_back_the_logged_run(recorded):
    from sim.recording_io import read_recording

    path, scenario, episode, _ = recorded
    run = read_recording(path)
    assert run.positions.shape == (episode.physics.steps + 1, scenario.pack.count, 2)
    assert np.allclose(run.positions[-1], episode.physics.positions, atol=1e-3)
    assert run.belief is not None and run.belief.shape == (512, 512)
    assert len(run.obstacles) == len(episode.setup.world.obstacles)


def test_the_default_blueprint_travels_with_the_recording(recorded):
    import warnings

    import rerun.chunk as rc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = rc.RrdReader(recorded[0])
        assert [entry.application_id for entry in reader.blueprints()] == ["packexplore"]
        assert len(reader.recordings()) == 1


def test_steps_buffered_since_the_last_flush_reach_the_file_at_close(tmp_path):
    """One long iteration, never flushed: every step reaches the file at close, values intact."""
    from sim.world import World

    rng = np.random.default_rng(3)
    path = tmp_path / "buffered.rrd"
    recorder = Recorder(path, "buffered", 1.5)
    recorder.start("", World(64, 64, ()), 4)
    logged = []
    for step in range(700):
        positions = rng.uniform(0, 64, (4, 2))
        links = np.argwhere(np.triu(rng.random((4, 4)) < rng.random(), 1))  # 0 to 6 pairs
        recorder.physics_step(step, 0.05 * step, positions, links, float(step) - 0.5)
        logged.append((positions, positions[links]))
    recorder.close()
    robots = entity_rows(path, "/world/robots")
    strips = entity_rows(path, "/world/links")
    margins = entity_rows(path, "/metrics/min_link_margin")
    assert [row["physics_step"] for row in robots] == list(range(700))
    assert [row["physics_step"] for row in strips] == list(range(700))
    assert [row["Scalars:scalars"] for row in margins] == [[step - 0.5] for step in range(700)]
    assert {len(links) for _, links in logged} >= {0, 6}  # empty and full partitions
    for (positions, links), robot_row, link_row in zip(logged, robots, strips, strict=True):
        assert np.array_equal(np.asarray(robot_row["Points2D:positions"]), positions.astype(np.float32))
        assert robot_row["Points2D:radii"] == [1.5] * 4 and robot_row["Points2D:labels"] == ["r0", "r1", "r2", "r3"]
        assert np.array_equal(np.asarray(link_row["LineStrips2D:strips"]).reshape(-1, 2, 2), links.astype(np.float32))


def _entity_rows(path, entity: str, column: str) -> list:
    import rerun.chunk as rrc

    rows = []
    for chunk in rrc.RrdReader(path).stream():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            if column in batch.schema.names:
                rows += batch.column(column).to_pylist()
    return rows


def test_the_base_its_route_its_links_and_the_events_are_recorded(tmp_path):
    from sim.recording_io import read_recording

    path = tmp_path / "base.rrd"
    base = {"route": [[37.0, 40.0], [120.0, 40.0]], "speed": 3.0}
    events = [{"kind": "robot_join", "position": [60.0, 60.0], "at_iteration": 2},
              {"kind": "robot_failure", "robot": 1, "at": 4.0}]  # fmt: skip
    scenario, episode, summary = _record(path, 6, base=base, events=events)
    recording = read_recording(path)
    assert recording.positions.shape[1:] == (6, 2)  # r0..r4, then r5 from its join on (NaN before)
    assert np.isnan(recording.positions[0, 5]).all() and np.isfinite(recording.positions[-1]).all()
    base_points = _entity_rows(path, "/world/base", "Points2D:positions")
    assert len(base_points) == len(recording.steps)  # the base at every physics step
    assert _entity_rows(path, "/world/base/route", "LineStrips2D:strips")
    texts = [text[0] for text in _entity_rows(path, "/events", "TextLog:text")]
    assert any(text.startswith("event robot_join") for text in texts)
    assert any(text.startswith("event robot_failure r1") for text in texts)
    # a link to the base is a strip ending at the base
    strips = [np.asarray(strip) for row in _entity_rows(path, "/world/links", "LineStrips2D:strips") for strip in row]
    ends = np.concatenate([strip for strip in strips])
    assert np.any(np.all(np.isclose(ends, [37.0, 40.0]), axis=1))


def _views(container) -> list:
    """Every view under a blueprint container, depth first."""
    import rerun.blueprint as rrb

    found = []
    for item in getattr(container, "contents", None) or []:
        if isinstance(item, rrb.View):
            found.append(item)
        else:
            found.extend(_views(item))
    return found


def test_the_blueprint_has_a_time_series_per_unit_and_shows_the_config():
    import rerun.blueprint as rrb

    from sim.record import TIME_SERIES, blueprint

    views = _views(blueprint().root_container)
    series = [view for view in views if isinstance(view, rrb.TimeSeriesView)]
    # coverage (a fraction), link margin (map units) and solve time (ms) never share an axis
    assert sorted(view.origin for view in series) == sorted(entity for entity, _, _ in TIME_SERIES)
    assert {"metrics/coverage", "metrics/min_link_margin", "metrics/nlp_ms"} == {view.origin for view in series}
    assert all(view.contents == "$origin/**" for view in series)
    assert [view.origin for view in views if isinstance(view, rrb.TextDocumentView)] == ["config"]
    assert [view.origin for view in views if isinstance(view, rrb.TextLogView)] == ["events"]
