"""The envs' time features read the world's local clock, daylight saving included."""

from __future__ import annotations

import math
from datetime import UTC, date, datetime
from zoneinfo import ZoneInfo

import gymnasium as gym
import numpy as np
import pytest

import chronoenv  # noqa: F401  (registers the ids)
from chronoenv.data.synthetic import synthetic_world
from chronoenv.envs import ENV_IDS
from chronoenv.envs.common import ActClock

ZONE = "America/New_York"
# Monday 2024-02-26 00:00 UTC: the act part (the second week) holds the change to summer
# time on Sunday 2024-03-10.
START = datetime(2024, 2, 26, tzinfo=UTC).timestamp()


@pytest.fixture(scope="module")
def world():
    return synthetic_world(n_rooms=4, weeks=2, learn_weeks=1, start=START, timezone=ZONE)


def naive_features(t: float) -> list[float]:
    """cos/sin of the local time of day and of week at unix time t, from the calendar."""
    local = datetime.fromtimestamp(t, ZoneInfo(ZONE))
    day_seconds = local.hour * 3600 + local.minute * 60 + local.second + local.microsecond / 1e6
    days = (local.date() - date(1970, 1, 1)).days
    week_seconds = (days % 7) * 86400 + day_seconds
    day_angle, week_angle = 2 * math.pi * day_seconds / 86400, 2 * math.pi * week_seconds / 604800
    return [math.cos(day_angle), math.sin(day_angle), math.cos(week_angle), math.sin(week_angle)]


def test_clock_features_are_local_across_the_change_to_summer_time(world):
    clock = ActClock.of(world)
    cells = np.linspace(0, clock.count - 1, 97).astype(int)
    expected = np.array([naive_features(float(clock.times[c])) for c in cells])
    np.testing.assert_allclose(clock.features[cells], expected, atol=2e-6)
    offsets = {
        datetime.fromtimestamp(float(clock.times[c]), ZoneInfo(ZONE)).utcoffset() for c in cells
    }
    assert len(offsets) == 2  # both sides of the change are checked


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_observes_the_local_time_of_its_clock_cell(world, env_id):
    env = gym.make(env_id, config={"world": world, "predictor": "static"})
    clock = env.unwrapped.clock
    for seed in range(3):
        observation, info = env.reset(seed=seed)
        cell_start = float(clock.times[clock.cell(info["sim_time"])])
        np.testing.assert_allclose(observation["time"], naive_features(cell_start), atol=2e-6)
    env.close()
