"""`planners.rl.agent.agent_env_mismatch`: what differs between an agent's training record
and the env it is to act in, said without any command-line wording (compare adds its flag)."""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import pytest

import chronoenv.envs  # noqa: F401 (registers the envs)
from planners.rl.agent import agent_env_mismatch

SMALL = {"n_rooms": 3, "weeks": 2, "learn_weeks": 1}


@pytest.fixture(scope="module")
def env():
    env = gym.make("chronoenv/TopoNav-v0", config={"world_options": SMALL, "predictor": "static"})
    yield env
    env.close()


def record_of(world_options: dict):
    return SimpleNamespace(env_config={"world": "synthetic", "world_options": world_options})


def spaces_of(env) -> tuple:
    return env.observation_space, env.action_space


def test_the_same_world_and_spaces_match(env):
    assert agent_env_mismatch(record_of(SMALL), spaces_of(env), env) is None


def test_another_world_config_is_a_neutral_one_line_error(env):
    trained = {**SMALL, "n_rooms": 4}
    with pytest.raises(ValueError) as err:
        agent_env_mismatch(record_of(trained), spaces_of(env), env)
    assert str(err.value) == f"trained on world_options {trained!r}, compared on {SMALL!r}"


def test_another_action_space_names_the_space_and_no_flag(env):
    spaces = (env.observation_space, gym.spaces.Discrete(env.action_space.n + 1))
    with pytest.raises(ValueError, match=r"^its action space .* is not the env's") as err:
        agent_env_mismatch(record_of(SMALL), spaces, env)
    assert "--" not in str(err.value)


def test_another_world_seed_is_the_line_to_report(env):
    line = agent_env_mismatch(record_of({**SMALL, "seed": 1}), spaces_of(env), env)
    assert line == "trained on world seed 1, compared on seed 0"
