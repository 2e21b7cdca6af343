import pytest

from sim.config import WorldConfig
from sim.mapgen import generate
from sim.world import World


@pytest.fixture(scope="session")
def dense_world() -> World:
    return World(512, 512, tuple(generate(WorldConfig(generator="dense", seed=1))))
