"""End to end: the pack explores an office map loaded from a map_saver file."""

from __future__ import annotations

import pytest

from sim.loop import Episode
from sim.maps import write_map_saver
from sim.scenario import Scenario
from sim.setup import prepare
from tests.sim.maps.mapfiles import office_cells


@pytest.mark.slow
def test_the_pack_explores_a_loaded_office_to_90_percent_without_violations(tmp_path):
    write_map_saver(office_cells(), tmp_path / "office.yaml", resolution=0.05, origin=(-5.0, -4.0))
    scenario = Scenario().replace(
        map={"path": str(tmp_path / "office.yaml")}, run={"coverage_target": 0.9, "max_iterations": 300}
    )
    setup = prepare(scenario)
    assert setup.world.width == 192 and setup.world.height == 152  # cropped to the building
    summary = Episode(setup).run()
    assert summary.connectivity_violations == 0
    assert summary.coverage_final >= 0.9, f"{summary.termination} after {summary.iterations} iterations"
