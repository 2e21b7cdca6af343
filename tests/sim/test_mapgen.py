"""Built-in generators: deterministic, start area clear, one connected free region."""

import dataclasses

import numpy as np
import pytest
import shapely
from shapely.geometry import Point

from sim.config import MAP_GENERATORS, WorldConfig
from sim.coverage import unreachable_regions
from sim.mapgen import START_KEEPOUT, generate
from sim.world import World

BUILT = [g for g in MAP_GENERATORS if g != "empty"]


@pytest.mark.parametrize("generator", BUILT)
def test_same_seed_same_map(generator):
    config = WorldConfig(generator=generator, seed=7)
    first, second = generate(config), generate(dataclasses.replace(config))
    assert len(first) == len(second) > 0
    assert all(a.equals_exact(b, 0.0) for a, b in zip(first, second, strict=True))


@pytest.mark.parametrize("generator", BUILT)
def test_different_seeds_differ(generator):
    first = shapely.union_all(generate(WorldConfig(generator=generator, seed=1)))
    second = shapely.union_all(generate(WorldConfig(generator=generator, seed=2)))
    assert not first.equals(second)


@pytest.mark.parametrize("generator", BUILT)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_free_space_is_one_region_and_the_start_is_clear(generator, seed):
    config = WorldConfig(generator=generator, seed=seed)
    world = World(config.width, config.height, tuple(generate(config)))
    assert all(polygon.is_valid for polygon in world.obstacles)
    start = np.array([config.start_point])
    assert world.clearance(start)[0] >= START_KEEPOUT / 2 - 1e-9
    assert unreachable_regions(world, start) == []


def test_sparse_has_fewer_larger_obstacles_than_dense():
    sparse = generate(WorldConfig(generator="sparse"))
    dense = generate(WorldConfig(generator="dense"))
    assert len(sparse) < len(dense)
    assert np.mean([p.area for p in sparse]) > 5 * np.mean([p.area for p in dense])


def test_obstacle_count_is_honoured():
    assert len(generate(WorldConfig(generator="dense", obstacles=12))) == 12
    assert Point(40, 40).buffer(1).disjoint(shapely.union_all(generate(WorldConfig(generator="dense"))))
