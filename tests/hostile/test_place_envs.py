"""The place envs under hostile use: actions outside the space, steps outside an episode,
success reported at every end; every env's config keys declared once."""

from __future__ import annotations

from dataclasses import fields

import gymnasium as gym
import numpy as np
import pytest

from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.envs.common import ResetNeeded

SMALL = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}
PLACE_ENVS = ["chronoenv/InfoTerminal-v0", "chronoenv/PersonSearch-v0"]
BASE_KEYS = {"world", "world_options", "data_dir", "predictor", "forecast_step"}


def make(env_id: str, **config):
    # unwrapped: the env's own checks, not Gymnasium's wrappers
    return gym.make(env_id, config={**SMALL, **config}).unwrapped


@pytest.mark.parametrize("env_id", PLACE_ENVS)
@pytest.mark.parametrize("action", [1.7, "0", -1, 99, None, [0]])
def test_actions_outside_the_space_raise(env_id, action):
    env = make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(action)


@pytest.mark.parametrize("env_id", PLACE_ENVS)
def test_integer_arrays_are_actions(env_id):
    env, plain = make(env_id), make(env_id)
    obs, _ = env.reset(seed=0)
    plain.reset(seed=0)
    node = int(obs["node"])
    for action in (np.int64(node), np.array(node)):
        got, reward, *_, info = env.step(action)
        want, plain_reward, *_, plain_info = plain.step(node)
        assert (reward, info["sim_time"]) == (plain_reward, plain_info["sim_time"])
        for key, value in want.items():
            np.testing.assert_array_equal(got[key], value)


@pytest.mark.parametrize("env_id", PLACE_ENVS)
def test_steps_outside_an_episode_raise_reset_needed(env_id):
    env = make(env_id, time_budget=200.0) if "Search" in env_id else make(env_id)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    obs, _ = env.reset(seed=1)
    ended = False
    for _ in range(10_000):
        obs, _, terminated, truncated, _ = env.step(obs["node"])
        if terminated or truncated:
            ended = True
            break
    assert ended
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(obs["node"])
    env.reset(seed=2)
    env.step(0)  # a new episode steps again


def run_to_end(env, seed: int):
    """Stay in place until the episode ends: (infos of the steps, terminated)."""
    obs, info = env.reset(seed=seed)
    assert "is_success" not in info
    infos = []
    while True:
        obs, _, terminated, truncated, info = env.step(obs["node"])
        infos.append(info)
        if terminated or truncated:
            return infos, terminated


def test_a_served_shift_ends_in_success():
    infos, terminated = run_to_end(make("chronoenv/InfoTerminal-v0", slot_minutes=300.0), 0)
    assert terminated and infos[-1]["is_success"] is True
    assert all("is_success" not in info for info in infos[:-1])


def test_search_success_is_whether_the_person_was_found():
    env = make("chronoenv/PersonSearch-v0", time_budget=300.0)
    outcomes = set()
    for seed in range(30):
        infos, terminated = run_to_end(env, seed)
        assert infos[-1]["is_success"] is terminated is infos[-1]["found"]
        assert all("is_success" not in info for info in infos[:-1])
        outcomes.add(terminated)
    assert outcomes == {True, False}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_config_keys_are_the_settings_fields_and_the_base_keys(env_id):
    env = make(env_id)
    names = {f.name for f in fields(type(env).settings_class)}
    assert set(env.default_config()) == BASE_KEYS | names
    assert set(ENV_TASKS[env_id].settings) <= names
    assert env.settings == type(env).settings_class.from_config(env.default_config())
