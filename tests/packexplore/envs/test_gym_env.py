"""The Gymnasium environment: Gymnasium's own checker, ``gymnasium.make`` by id, reward, info."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tests.packexplore.envs.conftest import SMALL, require

gymnasium = require("gymnasium")
require("pettingzoo")

ENV_ID = "packexplore.envs:packexplore/Pack-v0"


def _env(**kwargs):
    from packexplore.envs.gym_env import PackEnv

    return PackEnv(overrides=SMALL, max_steps=4, **kwargs)


def test_gymnasiums_env_checker_passes():
    from gymnasium.utils.env_checker import check_env

    check_env(_env(random_map=True), skip_render_check=True)


def test_make_by_the_module_qualified_id_needs_nothing_imported_first():
    code = (
        "import sys, gymnasium\n"
        "assert 'packexplore' not in sys.modules\n"
        f"env = gymnasium.make({ENV_ID!r}, overrides={SMALL!r}, max_steps=2)\n"
        "obs, info = env.reset(seed=3)\n"
        "obs, reward, terminated, truncated, info = env.step(env.action_space.sample())\n"
        "print(type(env.unwrapped).__name__, obs['belief'].shape, info['connectivity_violations'])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["PackEnv", "(96,", "96)", "0"]


def test_the_reward_is_new_cells_minus_the_distance_cost_and_configurable():
    env = _env(cell_reward=2.0, distance_cost=0.5)
    obs, _ = env.reset(seed=0)
    known = np.count_nonzero(obs["belief"])
    obs, reward, _, _, info = env.step(np.float32([[0.5, 0.5]] * 3))
    assert info["new_cells"] > 0 and info["distance"] > 0
    assert reward == pytest.approx(2.0 * info["new_cells"] - 0.5 * info["distance"])
    # the new cells are cells of the belief map that were unknown before the step
    assert 0 < info["new_cells"] <= np.count_nonzero(obs["belief"]) - known


def test_an_admissible_action_passes_the_shield_unchanged():
    env = _env()
    obs, _ = env.reset(seed=0)
    stay = obs["positions"] / np.float32([96, 96])
    _, _, _, _, info = env.step(stay)
    assert info["shield_shift_total"] == pytest.approx(0.0, abs=1e-4)
    assert not info["shield_held"] and info["reached"]
    # the whole pack a few cells to the right, into space it has seen free: also unchanged
    positions = env.unwrapped.pack.episode.physics.positions
    _, _, _, _, info = env.step(((positions + (6.0, 0.0)) / 96).astype(np.float32))
    assert info["shield_shift_total"] < 1e-4
    assert info["reached"]


def test_an_action_that_would_split_the_pack_is_projected_and_reported():
    env = _env()
    env.reset(seed=0)
    pack = env.unwrapped.pack
    positions = pack.episode.physics.positions
    request = positions.copy()
    request[2] = (80.0, 80.0)  # far beyond R_c of the others, which stay
    _, _, _, _, info = env.step((request / 96).astype(np.float32))
    assert info["shield_shift"][2] > 0
    assert info["shield_shift_total"] == pytest.approx(info["shield_shift"].sum())
    assert info["connectivity_violations"] == 0
    after = pack.episode.physics.positions
    gaps = np.linalg.norm(after[:, None] - after[None], axis=2)
    assert np.sort(gaps[2])[1] <= pack.scenario.comm.range  # robot 2 still has a neighbour within R_c


def test_terminated_at_the_coverage_target_truncated_at_the_step_limit():
    from packexplore.envs.gym_env import PackEnv

    env = _env()
    env.reset(seed=0)
    for _ in range(4):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
    assert truncated and not terminated and info["termination"] == "max iterations"
    done = PackEnv(overrides={**SMALL, "run": {"coverage_target": 0.3}})
    _, info = done.reset(seed=0)
    assert info["coverage"] < 0.3
    _, _, terminated, truncated, info = done.step(np.float32([[0.5, 0.5]] * 3))
    assert terminated and not truncated and info["termination"] == "coverage target reached"


def test_a_target_met_at_reset_terminates_the_first_step_without_motion():
    from packexplore.envs.gym_env import PackEnv

    env = PackEnv(overrides={**SMALL, "run": {"coverage_target": 0.05}})
    _, info = env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.float32([[0.9, 0.9]] * 3))
    assert terminated and reward == 0.0 and info["shield_held"] and info["distance"] == 0.0


def test_the_speed_benchmark_runs_the_readme_loop_on_both_envs():
    from tests.test_bench import _bench

    done = _bench("env", "--size", "64", "--robots", "2", "--steps", "2", "--episodes", "1")
    assert done.returncode == 0, done.stderr
    rows = {line.split()[0]: line.split() for line in done.stdout.splitlines()[2:]}
    assert set(rows) == {"gymnasium", "pettingzoo"}
    assert all(float(row[1]) > 0 and row[-1] == "2" for row in rows.values())


def test_a_seeded_episode_is_the_same_every_time():
    from gymnasium.utils.env_checker import data_equivalence

    def rollout(seed: int) -> list:
        env = _env(random_map=True)
        trace = [env.reset(seed=seed)]
        env.action_space.seed(seed)
        done = False
        while not done:
            step = env.step(env.action_space.sample())
            trace.append(step)
            done = step[2] or step[3]
        return trace

    first, second = rollout(11), rollout(11)
    assert len(first) == 5
    assert data_equivalence(first, second)
    assert not data_equivalence(first, rollout(12))


def test_bad_keywords_and_actions_get_one_clear_line():
    from packexplore.envs.gym_env import PackEnv
    from sim.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=r"\[pack\]: unknown key 'cont'; did you mean 'count'"):
        PackEnv(overrides={"pack": {"cont": 3}})
    env = _env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action has shape \(4,\); expected \(3, 2\)"):
        env.step(np.zeros(4, dtype=np.float32))


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.full((3, 2), np.nan), r"action holds nan; expected \(3, 2\) finite map fractions"),
        (np.full((3, 2), np.inf), r"action holds inf"),
        ([["a", "b"]] * 3, r"action .*: expected \(3, 2\) finite map fractions"),
        ([[0.1], [0.2, 0.3], [0.4, 0.5]], r"action .*: expected \(3, 2\)"),
        (np.ones((3, 2), dtype=complex), r"expected \(3, 2\) finite map fractions"),
    ],
)
def test_an_action_that_is_no_target_is_a_clear_value_error(action, message):
    env = _env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_an_unknown_keyword_of_make_is_a_clear_value_error():
    with pytest.raises(ValueError, match=r"gymnasium.make\(max_step=...\): unknown argument; did you mean 'max_steps'"):
        gymnasium.make(ENV_ID, max_step=3)
    with pytest.raises(ValueError, match=r"gymnasium.make\(robots=...\): unknown argument; .*'count'"):
        gymnasium.make(ENV_ID, robots=2)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cell_reward": float("nan")}, r"cell_reward=nan: expected a finite number"),
        ({"distance_cost": "a"}, r"distance_cost='a': expected a finite number"),
        ({"random_map": 3}, r"random_map=3: expected True or False"),
        ({"overrides": {"pack": 3}}, r"overrides=\{'pack': 3\}: expected tables of keys"),
    ],
)
def test_bad_keyword_values_of_make_are_a_clear_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gymnasium.make(ENV_ID, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cell_reward": float("nan")}, r"cell_reward=nan: expected a finite number"),
        ({"distance_cost": "a"}, r"distance_cost='a': expected a finite number"),
        ({"random_map": 3}, r"random_map=3: expected True or False"),
        ({"overrides": {"pack": 3}}, r"overrides=\{'pack': 3\}: expected tables of keys"),
        ({"overrides": [1]}, r"overrides=\[1\]: expected tables of keys"),
        ({"scenario": 3}, r"scenario=3: expected a scenario name"),
    ],
)
def test_bad_keyword_values_are_a_clear_value_error(kwargs, message):
    from packexplore.envs.gym_env import PackEnv
    from packexplore.envs.pack_v0 import parallel_env

    for make in (PackEnv, parallel_env):
        with pytest.raises(ValueError, match=message):
            make(**kwargs)


@pytest.mark.parametrize(
    ("scenario", "overrides", "message"),
    [
        ("paper-sparse", {"run": {"planner": "fixed-base"}}, r"planner = 'fixed-base' ties the pack to a base"),
        # issue #16's and #15's scenarios, where they exist: a base, scripted events, a wall-aware radio
        ("base-centre", {}, r"has \[base\]"),
        ("relay-failure", {}, r"has \[events\]"),
        ("office-line-of-sight", {}, r"\[comm\] model = 'line-of-sight': the shield judges links with the disc"),
    ],
)
def test_what_the_shield_cannot_keep_connected_is_refused(scenario, overrides, message):
    from packexplore.envs.gym_env import PackEnv
    from sim.scenario import SCENARIO_DIR, ScenarioError

    if not (SCENARIO_DIR / f"{scenario}.toml").is_file():
        pytest.skip(f"no scenario {scenario!r} on this branch")
    with pytest.raises(ScenarioError, match=message):
        PackEnv(scenario=scenario, overrides=overrides)
