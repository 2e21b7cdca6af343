"""The shield's promise on the physics: random actions on random small worlds never disconnect the pack."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sim.scenario import ScenarioError
from tests.packexplore.envs.conftest import require

require("gymnasium")

STEPS = 4


@pytest.mark.slow
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    generator=st.sampled_from(["dense", "sparse", "office", "maze", "empty"]),
    map_seed=st.integers(0, 10_000),
    robots=st.integers(2, 5),
    comm_range=st.floats(25.0, 45.0),
    actions=st.lists(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=5, max_size=5),
                     min_size=STEPS, max_size=STEPS),
)  # fmt: skip
def test_random_actions_on_random_small_worlds_never_disconnect(generator, map_seed, robots, comm_range, actions):
    from packexplore.envs.gym_env import PackEnv

    overrides = {"map": {"width": 112, "height": 112, "generator": generator, "seed": map_seed, "start": [28, 28]},
                 "pack": {"count": robots}, "comm": {"range": comm_range}}  # fmt: skip
    try:
        env = PackEnv(overrides=overrides, max_steps=STEPS)
    except ScenarioError:
        assume(False)  # e.g. the generator left no room for the start formation
    env.reset(seed=map_seed)
    pack = env.pack
    for action in actions:
        _, _, terminated, truncated, info = env.step(np.asarray(action[:robots], dtype=np.float32))
        assert info["connectivity_violations"] == 0
        if terminated or truncated:
            break
    summary = pack.episode.summary
    assert summary.connectivity_violations == 0
    assert summary.min_link_margin is not None and summary.min_link_margin > 0
