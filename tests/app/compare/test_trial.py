"""The trial function on the built-in synthetic world: pure, paired across rows, costs as
documented."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from chronoenv.app.compare.forecasts import (
    act_grid,
    part_truth,
    part_view,
    prediction_error,
    world_of,
)
from chronoenv.app.compare.specs import TrialSpec, WorldSpec
from chronoenv.app.compare.task_envs import TASKS, make_env
from chronoenv.app.compare.trial import (
    build_forecast_for,
    execute,
    forecast_key,
    run_trial,
    trial_episodes,
)
from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import HOUR, TimeGrid, TimeWindow

WORLD = WorldSpec()


def spec(task: str, model: str = "hist", episodes: int = 3, seed: int = 0, **options):
    return TrialSpec(
        WORLD,
        task,
        {"name": model},
        TASKS[task].planners[0],
        seed,
        episodes,
        TASKS[task].options(options),
    )


@pytest.mark.parametrize("task", ["nav", "terminal"])
def test_a_trial_is_a_pure_function_of_its_spec(task):
    trial = spec(task)
    first = run_trial(trial)
    assert run_trial(trial) == first
    assert run_trial(trial.as_dict()) == first
    # a forecast built elsewhere (as a sweep does) gives the same record
    assert run_trial(trial, build_forecast_for(trial)) == first
    assert first["status"] == "ok" and len(first["costs"]) == 3
    assert run_trial(dataclasses.replace(trial, seed=1))["costs"] != first["costs"]


@pytest.mark.parametrize(("task", "planner"), [(t, p) for t in TASKS for p in TASKS[t].planners])
def test_every_planner_of_every_task_runs(task, planner):
    trial = dataclasses.replace(spec(task, episodes=2), planner=planner)
    record = run_trial(trial)
    assert record["status"] == "ok" and len(record["costs"]) == 2
    assert all(np.isfinite(record["costs"])) and min(record["costs"]) >= -1e-9


def test_every_row_of_a_task_runs_the_same_episodes():
    task = TASKS["nav"]
    env = make_env(task, WORLD, task.options(), 900.0)
    try:
        rows = [spec("nav", model) for model in ("none", "oracle", "fremen")]
        episodes = [trial_episodes(task, env, s, s.options) for s in rows]
    finally:
        env.close()
    assert episodes[0] == episodes[1] == episodes[2]
    assert len({e["start_time"] for e in episodes[0]}) == 3


def test_rows_that_share_a_fit_share_a_forecast_key():
    assert forecast_key(spec("nav", "none")) is None
    assert forecast_key(spec("nav", "oracle")) is None
    assert forecast_key(spec("nav", seed=0)) == forecast_key(spec("nav", seed=1))
    assert forecast_key(spec("nav")) == forecast_key(spec("schedule"))  # both read edges
    assert forecast_key(spec("terminal")) != forecast_key(spec("search"))  # the person world


def test_the_oracle_terminal_misses_no_more_than_the_static_one():
    static = run_trial(spec("terminal", "none", episodes=4))["costs"]
    oracle = run_trial(spec("terminal", "oracle", episodes=4))["costs"]
    # the oracle's shift plan is the exact optimum of the env's reward on the truth
    assert all(o <= s + 1e-9 for o, s in zip(oracle, static, strict=True))
    assert min(oracle) >= -1e-9  # the upper bound is never beaten


def test_nav_costs_are_the_time_to_the_goal_or_the_budget():
    record = run_trial(spec("nav", "none", episodes=6, time_budget=1800.0))
    for cost, done in zip(record["costs"], record["done"], strict=True):
        assert (cost < 1800.0) if done else (cost == 1800.0)


def test_a_schedule_costs_its_missed_priority_and_day_fraction():
    task = TASKS["schedule"]
    options = task.options({"n_tasks": 2})
    env = make_env(task, WORLD, options, 900.0)
    try:
        world = env.unwrapped.world
        start = world.split_time + 8 * HOUR  # Monday 08:00 of the act part
        node = world.index_of_node("Corridor1")
        episode = {
            "start_time": start,
            "start_node": node,
            "seed": 0,
            # A fits (600 s wait, 300 s work); B's window is shorter than its work
            "tasks": [
                {
                    "node": node,
                    "opens": start + 600.0,
                    "closes": start + 1800.0,
                    "duration": 300.0,
                    "priority": 1,
                },
                {
                    "node": node,
                    "opens": start + 600.0,
                    "closes": start + 700.0,
                    "duration": 300.0,
                    "priority": 2,
                },
            ],
        }
        agent = task.make_agent(env, "oracle", "expected", options)
        result = task.run_episode(env, agent, episode, options)
    finally:
        env.close()
    assert result.cost == pytest.approx(2 + 900.0 / (10 * HOUR))
    assert not result.done


def test_time_windows_by_hand():
    monday = 1704067200.0  # 2024-01-01 00:00 UTC, a Monday
    times = monday + np.array([8.5, 7.99, 18.0, 5 * 24 + 9]) * HOUR  # the last: Saturday 9:00
    working = TimeWindow(8, 18, weekdays_only=True)
    np.testing.assert_array_equal(working.contains(times), [True, False, False, False])
    np.testing.assert_array_equal(TimeWindow(8, 18).contains(times), [True, False, False, True])
    assert TimeWindow.of([0, 24], "all").contains(times).all()
    assert TimeWindow.of(None, "all").always and not TimeWindow.of(None, "weekdays").always
    assert TimeWindow.of((8, 18), "weekdays") == working
    with pytest.raises(ValueError, match="hours"):
        TimeWindow(18, 8)
    with pytest.raises(ValueError, match="start_hours"):
        TimeWindow.of("8-18", "all", "start_hours")
    with pytest.raises(ValueError, match="days"):
        TimeWindow.of(None, "sundays")


def test_prediction_error_against_the_truth_by_hand():
    world = world_of(WORLD)
    grid = act_grid(world, 900.0)
    truth = part_truth(world, "edges", grid)
    shifted = Forecast(grid, truth.success + 0.1, truth.duration + 2.0, None, "shifted")
    window = TimeWindow(8.0, 18.0, True)
    errors = prediction_error(world, "edges", shifted, window.contains)
    inside = window.contains(grid.centres)
    assert errors["success_mse"] == pytest.approx(0.01)
    assert errors["duration_rmse"] == pytest.approx(2.0)
    crossing = (truth.success > 0.4) & (truth.success <= 0.5)  # the shift crosses 0.5
    assert errors["success_binary_error"] == pytest.approx(crossing[:, inside].mean())
    assert errors["success_binary_error_all"] == pytest.approx(crossing.mean())
    with pytest.raises(ValueError, match="window"):
        prediction_error(world, "edges", shifted, lambda t: np.zeros(t.shape, bool))


def test_a_forecast_that_does_not_fit_the_world_is_rejected():
    trial = spec("nav")
    good = build_forecast_for(trial)
    other = Forecast(
        TimeGrid(good.grid.start, 1800.0, 2), good.success[:, :2], good.duration[:, :2], None, "x"
    )
    with pytest.raises(ValueError, match="does not fit"):
        run_trial(trial, other)
    with pytest.raises(ValueError, match="takes no forecast"):
        run_trial(spec("nav", "none"), good)


def test_a_task_without_its_process_is_unsupported():
    edges_only = part_view(world_of(WORLD), "edges")
    assert "no people" in TASKS["terminal"].unsupported(edges_only)
    assert TASKS["nav"].unsupported(edges_only) is None


def failing(spec, forecast):
    raise RuntimeError("boom")


def test_execute_records_the_error_of_a_raising_trial():
    record = execute(failing, spec("nav"))
    assert record["status"] == "error"
    assert record["error"]["type"] == "RuntimeError" and record["error"]["message"] == "boom"
    assert "failing" in record["error"]["where"]
    assert record["seconds"] >= 0 and isinstance(record["pid"], int)
    assert record["key"] == spec("nav").key


def test_bad_trial_settings_are_named():
    with pytest.raises(ValueError, match="unknown option"):
        TASKS["nav"].options({"budget": 1})
    with pytest.raises(ValueError, match="planner"):
        run_trial(dataclasses.replace(spec("nav"), planner="astar"))
    with pytest.raises(ValueError, match="unknown task"):
        run_trial(dataclasses.replace(spec("nav"), task="fly"))
