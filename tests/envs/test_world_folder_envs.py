"""Every registered env runs on a world folder named by its path in the config."""

from __future__ import annotations

import gymnasium as gym
import pytest
from world_folders import write_office

from chronoenv.envs import ENV_IDS


@pytest.fixture(scope="module")
def office(tmp_path_factory):
    return write_office(tmp_path_factory.mktemp("office"), n_rooms=10, days=14)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_an_env_runs_on_a_world_folder(office, env_id):
    env = gym.make(env_id, config={"world": str(office), "predictor": "static"})
    _, info = env.reset(seed=0)
    world = env.unwrapped.world
    assert (world.name, len(world.nodes), world.timezone) == ("office", 20, "Europe/London")
    mask = info["action_mask"]
    *_, info = env.step(int(mask.nonzero()[0][0]))
    assert info["sim_time"] >= world.act_span[0]
    env.close()
