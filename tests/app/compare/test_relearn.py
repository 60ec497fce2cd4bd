"""Nightly relearning: the attempts the robot made on one act day change the next day's
forecast of the edges it tried, and only those."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from chronoenv.app.compare import trial
from chronoenv.app.compare.forecasts import model_forecast
from chronoenv.app.compare.relearn import NightlyRelearner
from chronoenv.core.timegrid import DAY, HOUR
from chronoenv.data.synthetic import synthetic_world
from chronoenv.tasks.definition import EpisodeResult
from predictors import Hist

EDGE = ("Corridor0", "Corridor1")


@pytest.fixture(scope="module")
def world():
    return synthetic_world(n_rooms=4, weeks=2, learn_weeks=1)


def failures_on_the_first_act_day(world, e: int, n: int = 40):
    """n failed attempts (60 s) on edge e between 10:00 and 11:00 of the act part's Monday."""
    times = world.split_time + 10 * HOUR + np.linspace(0, HOUR, n, endpoint=False)
    return [(e, float(t), 60.0, False) for t in times]


@pytest.mark.parametrize(
    "name",
    ["hist", pytest.param("hyt-em", marks=pytest.mark.slow)],  # the refit path
)
def test_a_night_of_failures_lowers_the_next_days_forecast_of_the_edge_tried(world, name):
    e = world.edge_index[EDGE]
    base = model_forecast(world, "edges", {"name": name}, 900.0)
    relearner = NightlyRelearner(world, {"name": name}, base)
    after = relearner.night(failures_on_the_first_act_day(world, e))
    tuesday_ten = base.grid.index(world.split_time + DAY + 10.5 * HOUR)
    assert after.success[e, tuesday_ten] < base.success[e, tuesday_ten] - 0.05
    others = np.arange(len(world.edges)) != e
    np.testing.assert_array_equal(after.success[others], base.success[others])
    np.testing.assert_array_equal(after.duration[others], base.duration[others])
    assert ((after.success >= 0) & (after.success <= 1)).all()
    # A night without attempts keeps the forecast; the update is cumulative.
    assert relearner.night([]) is after


def test_partial_fit_equals_a_fit_on_learn_and_observed_for_hist(world):
    # Hist's partial_fit adds samples to its bins: the nightly update equals a batch fit on
    # the learn part plus the day's attempts.
    e = world.edge_index[EDGE]
    base = model_forecast(world, "edges", {"name": "hist"}, 900.0)
    day = failures_on_the_first_act_day(world, e)
    after = NightlyRelearner(world, {"name": "hist"}, base).night(day)
    times, durations, success = world.edge_samples(e)
    t = np.concatenate([times, [a[1] for a in day]])
    y = np.concatenate([success.astype(float), np.zeros(len(day))])
    batch = Hist().fit(t[:, None], y).predict(base.grid.centres[:, None])
    np.testing.assert_allclose(after.success[e], np.clip(batch, 0, 1))
    d = np.concatenate([durations, [a[2] for a in day]])
    batch_d = Hist().fit(t[:, None], d).predict(base.grid.centres[:, None])
    np.testing.assert_allclose(after.duration[e], np.clip(batch_d, d.min(), d.max()))


def test_the_relearn_option_reaches_the_edge_tasks_only():
    from chronoenv.app.compare.command import _relearn
    from chronoenv.app.compare.comparison import Comparison
    from chronoenv.app.compare.task_envs import task_named

    nav, search = task_named("nav"), task_named("search")
    assert Comparison().task_options(nav)["relearn"] == ["episode", "daily"]
    assert Comparison(relearn=_relearn("none")).task_options(nav)["relearn"] == []
    assert Comparison(relearn=_relearn("daily")).task_options(nav)["relearn"] == ["daily"]
    assert "relearn" not in Comparison().task_options(search)
    with pytest.raises(ValueError, match="relearn"):
        nav.options({"relearn": ["weekly"]})


def test_the_night_falls_at_the_worlds_local_midnight(monkeypatch):
    # Tokyo is UTC+9: a working day 08:00-18:00 local straddles midnight UTC, and must still
    # be one day of attempts (one night between two local days, none inside one).
    nights: list[list] = []

    class Relearner:
        def __init__(self, world, model, forecast):
            pass

        def night(self, today):
            nights.append(list(today))
            return f"forecast after night {len(nights)}"

    agents: list[str] = []

    class Task:
        def make_agent(self, env, forecast, planner, options):
            agents.append(forecast)
            return forecast

        def run_episode(self, env, agent, episode, options):
            return EpisodeResult(0.0, True, ((0, episode["start_time"], 1.0, True),))

    world = SimpleNamespace(timezone="Asia/Tokyo")
    monkeypatch.setattr(trial, "NightlyRelearner", Relearner)
    monkeypatch.setattr(trial, "env_world", lambda env: world)
    midnight_utc = 1717200000.0  # 2024-06-01 00:00 UTC = 09:00 in Tokyo
    local_day = [midnight_utc - 30 * 60, midnight_utc + 3 * HOUR, midnight_utc + 8 * HOUR]
    next_day = [t + DAY for t in local_day]
    episodes = [{"start_time": t} for t in (*next_day, *local_day)]  # out of time order
    spec = SimpleNamespace(model=None, planner=None)
    results = trial._run_by_day(Task(), None, spec, {}, "learned", episodes)
    assert [r.attempts[0][1] for r in results] == [e["start_time"] for e in episodes]
    assert [[a[1] for a in night] for night in nights] == [local_day]
    assert agents == ["learned", "forecast after night 1"]
