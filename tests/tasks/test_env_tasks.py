"""The task table: the registered envs' defaults are their tasks' settings, compare runs the
same settings, drawn episodes start in the task's window; one rollout prices an episode."""

from __future__ import annotations

from datetime import datetime
from types import SimpleNamespace
from zoneinfo import ZoneInfo

import gymnasium as gym
import numpy as np
import pytest

from chronoenv.app.compare.task_envs import TASKS
from chronoenv.core.timegrid import DAY, HOUR, TimeWindow, seconds_of_week
from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.envs.common import daily_starts, local_label
from chronoenv.envs.topo_nav import TASK as NAV
from chronoenv.tasks.rollout import rollout

SMALL = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_registered_defaults_are_the_task_settings(env_id):
    env = gym.make(env_id, config=SMALL)
    task = ENV_TASKS[env_id]
    assert env.unwrapped.task is task
    assert {key: env.unwrapped.config[key] for key in task.settings} == dict(task.settings)


# An env need not be a compare task; those that are run the env's settings and cost.
@pytest.mark.parametrize("env_id", [i for i in ENV_IDS if ENV_TASKS[i].name in TASKS])
def test_compare_runs_the_task_settings(env_id):
    task = ENV_TASKS[env_id]
    compare = TASKS[task.name]
    options = compare.options()
    assert {key: options[key] for key in task.settings} == dict(task.settings)
    assert compare.cost_unit == task.cost_unit


def working_hours(times) -> np.ndarray:
    week = seconds_of_week(times)
    hour = (week % DAY) / HOUR
    return (week < 5 * DAY) & (hour >= 8) & (hour < 18)


@pytest.mark.parametrize("env_id", ["chronoenv/TopoNav-v0", "chronoenv/PersonSearch-v0"])
def test_drawn_episodes_start_on_weekdays_in_working_hours(env_id):
    env = gym.make(env_id, config=SMALL)
    starts = [env.reset(seed=seed)[1]["sim_time"] for seed in range(40)]
    assert working_hours(starts).all()
    anytime = gym.make(env_id, config={**SMALL, "start_hours": None, "start_days": "all"})
    starts = [anytime.reset(seed=seed)[1]["sim_time"] for seed in range(40)]
    assert not working_hours(starts).all()


def test_shifts_fall_on_the_start_days():
    env = gym.make("chronoenv/InfoTerminal-v0", config=SMALL)
    days = seconds_of_week(env.unwrapped.shift_starts) // DAY
    assert set(days.tolist()) == {0, 1, 2, 3, 4}
    every = gym.make("chronoenv/InfoTerminal-v0", config={**SMALL, "start_days": "all"})
    assert set((seconds_of_week(every.unwrapped.shift_starts) // DAY).tolist()) == set(range(7))
    with pytest.raises(ValueError, match="start_days"):
        gym.make("chronoenv/InfoTerminal-v0", config={**SMALL, "start_days": "sundays"})


class Waiter:
    """Always takes the wait action (TopoNav's last)."""

    def act(self, obs, info) -> int:
        return len(info["action_mask"]) - 1


def test_a_rollout_that_only_waits_costs_the_budget():
    config = {**SMALL, "time_budget": 600.0, "wait_seconds": 60.0}
    env = gym.make(NAV.env_id, config=config)
    calls = []
    episode = rollout(env, Waiter(), seed=3, on_step=calls.append)
    assert (episode.length, episode.invalid_actions, episode.success) == (10, 0, False)
    assert episode.elapsed == pytest.approx(600.0)
    assert episode.episode_return == pytest.approx(-10.0)  # minus minutes
    assert episode.cost == 600.0
    assert len(calls) == 11 and calls[0] is env
    record = episode.as_dict()
    assert record["return"] == episode.episode_return and "info" not in record


def test_a_rollout_needs_a_chronoenv_env():
    with pytest.raises(TypeError, match="chronoenv env"):
        rollout(gym.make("CartPole-v1"), Waiter())


def test_daily_starts_are_the_whole_days_of_the_act_part_on_the_window_days():
    friday = 1457049600.0  # 2016-03-04 00:00 UTC, a Friday
    clock = SimpleNamespace(
        start=friday + 9 * HOUR, end=friday + 4 * DAY + 12 * HOUR, timezone="UTC"
    )
    world = SimpleNamespace(name="w")
    weekdays, every_day = TimeWindow.of(None, "weekdays"), TimeWindow.of(None, "all")
    # Act part: Friday 09:00 to Tuesday 12:00. Friday 08:00 is before it; Tuesday 08:00 +
    # 10 h ends after it.
    assert daily_starts(world, clock, 8.0, 10 * HOUR, every_day, "shift").tolist() == [
        friday + DAY + 8 * HOUR,
        friday + 2 * DAY + 8 * HOUR,
        friday + 3 * DAY + 8 * HOUR,
    ]
    starts = daily_starts(world, clock, 10.0, 2 * HOUR, weekdays, "shift")
    assert starts.tolist() == [friday + 10 * HOUR, *(friday + d * DAY + 10 * HOUR for d in (3, 4))]
    assert not starts.flags.writeable
    with pytest.raises(ValueError, match="world 'w' holds no whole working day of 30 h"):
        daily_starts(world, clock, 8.0, 30 * HOUR, weekdays, "working day")


def test_daily_starts_and_titles_follow_the_local_clock_across_a_change():
    london = ZoneInfo("Europe/London")
    friday = datetime(2016, 3, 25, tzinfo=london).timestamp()  # Friday before summer time
    clock = SimpleNamespace(start=friday, end=friday + 5 * DAY, timezone="Europe/London")
    weekdays = TimeWindow.of(None, "weekdays")
    starts = daily_starts(SimpleNamespace(name="w"), clock, 8.0, 2 * HOUR, weekdays, "shift")
    expected = [datetime(2016, 3, day, 8, tzinfo=london).timestamp() for day in (25, 28, 29)]
    assert starts.tolist() == expected  # 08:00 GMT, then 08:00 BST (07:00 UTC)
    assert [local_label(t, "Europe/London") for t in starts[:2]] == [
        "Fri 2016-03-25 08:00",
        "Mon 2016-03-28 08:00",
    ]
    assert local_label(starts[1], "UTC") == "Mon 2016-03-28 07:00"
