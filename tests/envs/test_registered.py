"""Every registered id against Gymnasium's and SB3's env checkers, RL training smoke runs,
and the envs on the recorded worlds."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import chronoenv  # noqa: F401  (registers the ids)
from chronoenv.envs import ENV_IDS

SMALL_OFFICE = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}


@pytest.fixture
def one_torch_thread():
    """Small networks train faster on one thread than on threads fighting for the cores."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def checked_without_warnings(env) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
        sb3_check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_every_id_is_registered_and_made_through_gym_make():
    assert set(ENV_IDS) <= set(gym.registry)
    for env_id in ENV_IDS:
        env = gym.make(env_id, config=SMALL_OFFICE)
        assert env.spec.id == env_id


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checkers_pass(env_id):
    checked_without_warnings(gym.make(env_id, config=SMALL_OFFICE, render_mode="rgb_array"))


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checkers_pass_with_the_default_config(env_id):
    checked_without_warnings(gym.make(env_id))


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_ppo_learns_on_every_id(env_id, one_torch_thread):
    from stable_baselines3 import PPO

    env = gym.make(env_id, config=SMALL_OFFICE)
    model = PPO("MultiInputPolicy", env, n_steps=1024, seed=0, device="cpu")
    model.learn(2048)
    assert model.num_timesteps >= 2048


@pytest.mark.slow
def test_maskable_ppo_uses_the_toponav_masks(one_torch_thread):
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.utils import get_action_masks

    env = gym.make("chronoenv/TopoNav-v0", config=SMALL_OFFICE)
    model = MaskablePPO("MultiInputPolicy", env, n_steps=1024, seed=0, device="cpu")
    model.learn(2048)
    vec_env = model.get_env()
    obs = vec_env.reset()
    invalid = 0
    for _ in range(200):
        masks = get_action_masks(vec_env)
        action, _ = model.predict(obs, action_masks=masks)
        invalid += int(not masks[0, action[0]])
        obs, _, _, infos = vec_env.step(action)
        assert infos[0]["outcome"] != "invalid"
    assert invalid == 0


def test_recorded_presence_worlds_run_person_search_and_info_terminal(datasets):
    for env_id, world in (
        ("chronoenv/PersonSearch-v0", "witham_activity"),
        ("chronoenv/InfoTerminal-v0", "brayford"),
    ):
        env = gym.make(env_id, config={"world": world, "data_dir": datasets, "predictor": "hist"})
        obs, info = env.reset(seed=0)
        for _ in range(30):
            action = env.action_space.sample(mask=info["action_mask"])
            obs, reward, terminated, truncated, info = env.step(action)
            assert np.isfinite(reward) and env.observation_space.contains(obs)
            if terminated or truncated:
                obs, info = env.reset()


@pytest.mark.slow
def test_toponav_on_the_witham_map(datasets):
    env = gym.make(
        "chronoenv/TopoNav-v0",
        config={"world": "witham", "data_dir": datasets, "predictor": "hist"},
    )
    checked_without_warnings(env)
    world = env.unwrapped.world
    assert env.action_space.n == max(d for _, d in world.graph.out_degree) + 1
    obs, _ = env.reset(seed=0, options={"start_node": "LabDoor1", "goal": "LabDoor2"})
    assert obs["node"] == world.node_index["LabDoor1"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_each_id_is_registered_from_its_task_and_its_env_reads_that_task(env_id):
    from gymnasium.envs.registration import load_env_creator

    from chronoenv.envs import ENV_TASKS

    task = ENV_TASKS[env_id]
    spec = gym.spec(env_id)
    assert (spec.entry_point, spec.vector_entry_point) == (
        task.entry_point,
        task.vector_entry_point,
    )
    assert load_env_creator(task.entry_point).task is task
