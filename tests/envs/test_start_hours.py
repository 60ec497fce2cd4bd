"""TopoNav's start_hours: drawn episodes start within the working day."""

import gymnasium as gym
import pytest

import chronoenv  # noqa: F401  (registers the ids)


def test_start_hours_bound_the_drawn_start_times():
    env = gym.make("chronoenv/TopoNav-v0", config={"start_hours": (8, 18)})
    hours = []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        hours.append((info["sim_time"] % 86400) / 3600)
    assert min(hours) >= 8 and max(hours) < 18
    assert max(hours) - min(hours) > 5  # spread over the window, not one time


def test_vector_env_draws_within_the_same_hours():
    envs = gym.make_vec(
        "chronoenv/TopoNav-v0",
        num_envs=8,
        vectorization_mode="vector_entry_point",
        config={"start_hours": (9, 12)},
    )
    _, info = envs.reset(seed=1)
    hours = (info["sim_time"] % 86400) / 3600
    assert hours.min() >= 9 and hours.max() < 12


@pytest.mark.parametrize("bad", [(18, 8), (5,), "morning", (-1, 5)])
def test_bad_start_hours_are_rejected(bad):
    with pytest.raises(ValueError, match="start_hours"):
        gym.make("chronoenv/TopoNav-v0", config={"start_hours": bad})
