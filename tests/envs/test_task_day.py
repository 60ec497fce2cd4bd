"""TaskDay on the hand-made tiny map (deterministic travel, so every reward is known), the
checkers, bad input, and its planner baseline against the random policy."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from guards import COPIES, assert_same_results, no_hang
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from tiny_maps import SPLIT, tiny_map_world

import chronoenv
from chronoenv.envs.task_day import TASK_FIELDS, DayTasks, TaskDayEnv
from chronoenv.envs.topo_nav import CHUNK_CELLS
from chronoenv.tasks.day import DayAgent
from planners import TimeDependentPlanner
from planners.belief import EdgeBelief
from planners.rl import RandomAgent, evaluate_agent, summarize
from planners.rl.baselines import planner_agent

WORLD = tiny_map_world()
T0 = SPLIT + 7200.0  # every edge is open from here on
DAY_SECONDS = 7200.0
TASKS = [
    {"node": "C", "opens": T0 + 600, "closes": T0 + 1800, "duration": 300.0, "priority": 2},
    {"node": "B", "opens": T0, "closes": T0 + 100, "duration": 60.0, "priority": 1},
    {"node": "A", "opens": T0 + 3600, "closes": T0 + 3700, "duration": 50.0, "priority": 3},
]
SMALL_OFFICE = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}


def day_env(**config) -> TaskDayEnv:
    return TaskDayEnv(
        {"world": WORLD, "predictor": "oracle", "n_tasks": 3, "day_hours": 2.0, **config}
    )


def start(env):
    return env.reset(seed=0, options={"start_time": T0, "start_node": "A", "tasks": TASKS})


def test_a_day_by_hand_rewards_priorities_in_their_windows_and_time_used():
    env = day_env()
    obs, info = start(env)
    np.testing.assert_array_equal(info["action_mask"], [1, 1, 1, 1])
    np.testing.assert_allclose(obs["task_travel"], np.array([70.0, 30.0, 0.0]) / DAY_SECONDS)
    np.testing.assert_allclose(obs["task_priority"], [2 / 3, 1 / 3, 1.0])
    # Task 1 at B: 30 s there, done at once, 60 s.
    obs, reward, terminated, _, info = env.step(1)
    assert info["sim_time"] == T0 + 90.0 and obs["node"] == WORLD.node_index["B"]
    assert reward == pytest.approx(1 - 90.0 / DAY_SECONDS)
    assert not terminated and list(info["open_tasks"]) == [True, False, True]
    np.testing.assert_array_equal(info["action_mask"], [1, 0, 1, 1])
    # Task 0 at C: 40 s there, wait for the window (T0 + 600), 300 s. From C no edge leads
    # anywhere: task 2 (at A) can no longer be reached, so the day is over.
    obs, reward, terminated, truncated, info = env.step(0)
    assert info["sim_time"] == T0 + 900.0
    assert reward == pytest.approx(2 - 810.0 / DAY_SECONDS)
    assert terminated and not truncated
    assert info["missed_priority"] == 3.0 and info["is_success"] is False
    assert info["day_fraction"] == pytest.approx(900.0 / DAY_SECONDS)
    with pytest.raises(ResetNeeded):
        env.step(3)


def test_a_task_that_cannot_finish_in_its_window_is_masked():
    env = day_env()
    late = [dict(TASKS[0]), dict(TASKS[1], opens=T0, closes=T0 + 80.0), dict(TASKS[2])]
    obs, info = env.reset(seed=0, options={"start_time": T0, "start_node": "A", "tasks": late})
    np.testing.assert_array_equal(info["action_mask"], [1, 0, 1, 1])  # 30 + 60 s > 80 s
    assert obs["task_slack"][1] == 0.0


def test_waiting_and_masked_actions():
    env = day_env(wait_seconds=600.0, invalid_action_penalty=2.0)
    start(env)
    _, reward, _, _, info = env.step(3)  # wait: task 1's window (closes T0 + 100) is gone
    assert info["sim_time"] == T0 + 600.0
    assert reward == pytest.approx(-600.0 / DAY_SECONDS)
    assert not info["action_mask"][1]
    _, reward, _, _, info = env.step(1)  # masked: waits and pays the penalty
    assert info["sim_time"] == T0 + 1200.0
    assert reward == pytest.approx(-2.0 - 600.0 / DAY_SECONDS)


def test_doing_every_task_is_a_success():
    env = day_env()
    tasks = [TASKS[1], dict(TASKS[2], opens=T0 + 200, closes=T0 + 400), dict(TASKS[0])]
    env.reset(seed=0, options={"start_time": T0, "start_node": "A", "tasks": tasks})
    total, info = 0.0, {}
    for action in (0, 1, 2):  # B (done at +90), back to A (+120, wait to +200, +250), C
        _, reward, terminated, _, info = env.step(action)
        total += reward
    assert terminated and info["is_success"] and info["missed_priority"] == 0
    assert total == pytest.approx(6 - info["day_fraction"])


def test_the_checkers_pass_and_render_draws():
    env = gym.make("chronoenv/TaskDay-v0", config=SMALL_OFFICE, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    sb3_check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.dtype == np.uint8


def test_drawn_days_start_at_the_start_hour_on_weekdays():
    env = TaskDayEnv(SMALL_OFFICE)
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        week = (info["sim_time"] - chronoenv.core.timegrid.MONDAY_ORIGIN) % (7 * 86400)
        assert week // 86400 < 5 and (week % 86400) == 8 * 3600
        assert len(info["tasks"]) == env.settings.n_tasks and env.observation_space.contains(obs)


def test_drawn_tasks_are_listed_by_the_opening_of_their_windows():
    env = TaskDayEnv(SMALL_OFFICE)
    for seed in range(10):
        _, info = env.reset(seed=seed)
        opens = [task["opens"] for task in info["tasks"]]
        assert opens == sorted(opens)


def reference_day(settings, nodes, start, rng) -> list[dict]:
    """A day's tasks drawn as `DayTasks.drawn` documents them, one numpy draw per quantity,
    sorted by opening with Python's stable sort."""
    k = settings.n_tasks
    length = rng.uniform(*settings.window_seconds, k)
    opens = start + rng.uniform(0.0, 1.0, k) * (settings.day_seconds - length)
    node = nodes[rng.integers(0, nodes.size, k)]
    duration = rng.uniform(*settings.task_seconds, k)
    priority = rng.integers(1, settings.max_priority + 1, k)
    rows = zip(node.tolist(), opens.tolist(), (opens + length).tolist(), duration.tolist(),
               priority.astype(float).tolist(), strict=True)  # fmt: skip
    tasks = [dict(zip(TASK_FIELDS, row, strict=True)) for row in rows]
    return sorted(tasks, key=lambda task: task["opens"])


@pytest.mark.parametrize(
    "config", [{}, {"n_tasks": 1}, {"n_tasks": 13, "window_hours": [0.1, 3.0], "max_priority": 7}]
)
def test_drawn_tasks_and_the_draws_after_them_match_one_draw_per_quantity(config):
    env = TaskDayEnv({**SMALL_OFFICE, **config})
    for seed in range(20):
        rng, reference = np.random.default_rng(seed), np.random.default_rng(seed)
        start = 1.7e9 + 977.25 * seed
        drawn = DayTasks.drawn(env.settings, env.goal_nodes, start, rng)
        assert drawn.as_dicts() == reference_day(env.settings, env.goal_nodes, start, reference)
        assert rng.random() == reference.random()


def first_valid_task_day(env: TaskDayEnv, seed: int, options: dict | None) -> list:
    """(reward, sim_time, node) of each step doing the first valid task (else waiting)."""
    obs, info = env.reset(seed=seed, options=options)
    steps, done = [], False
    while not done:
        valid = np.flatnonzero(info["action_mask"][:-1])
        action = int(valid[0]) if valid.size else env.settings.n_tasks
        obs, reward, terminated, truncated, info = env.step(action)
        steps.append((reward, info["sim_time"], int(obs["node"])))
        done = terminated or truncated
    return steps


def test_a_drawn_day_given_back_as_options_replays_the_same_day():
    env = TaskDayEnv(SMALL_OFFICE)
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        day = {
            "start_time": info["sim_time"],
            "start_node": int(obs["node"]),
            "tasks": info["tasks"],
        }
        assert first_valid_task_day(env, seed, day) == first_valid_task_day(env, seed, None)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"tasks": TASKS[:2]}, "list of 3 task dicts"),
        ({"tasks": [*TASKS[:2], {"node": "A"}]}, "must be a dict with keys"),
        ({"tasks": [*TASKS[:2], dict(TASKS[2], node="Z")]}, "unknown node"),
        ({"tasks": [*TASKS[:2], dict(TASKS[2], priority=0)]}, "priority"),
        ({"tasks": [*TASKS[:2], dict(TASKS[2], opens=float("nan"))]}, "finite"),
        ({"when": 1}, "unknown reset option"),
    ],
)
def test_bad_options_raise(options, message):
    with pytest.raises(ValueError, match=message):
        day_env().reset(seed=0, options=options)


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"n_tasks": 0}, "n_tasks"),
        ({"day_hours": 20.0}, "midnight"),
        ({"window_hours": (1.0, 0.5)}, "window_hours"),
        ({"window_hours": (1.0, 3.0)}, "within the day"),
        ({"start_days": "sundays"}, "start_days"),
    ],
)
def test_bad_config_raises(config, message):
    with pytest.raises(ValueError, match=message):
        day_env(**config)


@pytest.mark.parametrize("action", [1.5, "0", None])
def test_actions_outside_the_space_raise(action):
    env = day_env()
    start(env)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_the_day_scheduler_beats_the_random_policy():
    env = gym.make("chronoenv/TaskDay-v0", config=SMALL_OFFICE)
    agent = planner_agent("chronoenv/TaskDay-v0", env)
    assert isinstance(agent, DayAgent)
    seeds = range(10)
    planned = summarize(evaluate_agent(agent, "chronoenv/TaskDay-v0", SMALL_OFFICE, seeds))
    random = summarize(evaluate_agent(RandomAgent(0), "chronoenv/TaskDay-v0", SMALL_OFFICE, seeds))
    assert planned["cost"] < random["cost"] - 1.0
    assert planned["success"] >= random["success"]


@pytest.mark.slow
def test_maskable_ppo_with_the_command_settings_schedules_about_as_well_as_the_scheduler(
    tmp_path,
):
    pytest.importorskip("sb3_contrib")
    from planners.rl import load_agent, train_agent
    from planners.rl.algorithms import DEFAULT_ALGO_KWARGS

    # The default world, one env, 16k steps of `chronoenv train`'s settings (under a minute).
    # Measured: cost 2.53 (52 % of the days wholly done) against the scheduler's 2.41 (50 %)
    # and random's 12.3 (0 %). Asserted: cost at most 1.5x the scheduler's and
    # success within 10 points.
    env_id, config = "chronoenv/TaskDay-v0", {"predictor": "hist"}
    train_agent(
        env_id,
        "maskable_ppo",
        16_384,
        "hist",
        seed=0,
        progress=False,
        save_path=tmp_path / "agent",
        algo_kwargs=DEFAULT_ALGO_KWARGS["maskable_ppo"],
    )
    seeds = range(1_000_000, 1_000_040)
    scheduler = planner_agent(env_id, gym.make(env_id, config=config))
    trained = load_agent(tmp_path / "agent").agent  # acting as `chronoenv train` evaluates
    agent = summarize(evaluate_agent(trained, env_id, config, seeds))
    planned = summarize(evaluate_agent(scheduler, env_id, config, seeds))
    random = summarize(evaluate_agent(RandomAgent(0), env_id, config, seeds))
    assert agent["cost"] <= 1.5 * planned["cost"] and agent["cost"] < 0.5 * random["cost"]
    assert agent["success"] >= planned["success"] - 0.1
    assert agent["invalid_actions"] == 0


def naive_task_observation(env: TaskDayEnv) -> tuple[dict, np.ndarray]:
    """The task entries and the mask from the planner's arrival times, in numpy."""
    tasks, t, day = env.tasks, env.unwrapped._time, env.settings.day_seconds
    arrival = env.planner.arrival_times(env.unwrapped._node, t)[tasks.node]
    finish = np.maximum(arrival, tasks.opens) + tasks.duration
    is_open = env.unwrapped._open
    feasible = is_open & (finish <= np.minimum(tasks.closes, env.unwrapped._day_end))
    travel = np.where(np.isfinite(arrival), arrival - t, day)
    values = {
        "opens": np.clip((tasks.opens - t) / day, 0.0, 1.0),
        "closes": np.clip((tasks.closes - t) / day, 0.0, 1.0),
        "duration": np.minimum(tasks.duration / day, 1.0),
        "priority": np.minimum(tasks.priority / env.settings.max_priority, 1.0),
        "travel": np.clip(travel / day, 0.0, 1.0),
        "slack": np.clip(np.where(feasible, tasks.closes - finish, 0.0) / day, 0.0, 1.0),
    }
    shown = {f"task_{k}": (is_open * v).astype(np.float32) for k, v in values.items()}
    return shown, np.append(feasible, True).astype(np.int8)


def naive_time_entries(env: TaskDayEnv) -> tuple[np.ndarray, np.ndarray]:
    """The "time" (hypertime features of the start of the robot's clock cell, a day and a
    week) and "day_elapsed" entries, from the clock's times."""
    from predictors.hypertime import hypertime_features

    clock, t = env.clock, env.unwrapped._time
    cell_start = clock.times[min(int((t - clock.origin) // clock.step), clock.times.size - 1)]
    time = hypertime_features(np.array([cell_start]), np.array([86400.0, 7 * 86400.0]))[0]
    elapsed = min((t - env.unwrapped._start) / env.settings.day_seconds, 1.0)
    return time.astype(np.float32), np.array([elapsed], np.float32)


@pytest.mark.parametrize("belief", [False, True])
def test_the_compiled_observation_equals_numpy_on_the_planner_arrivals(belief):
    from planners import TimeDependentPlanner
    from planners.belief import EdgeBelief

    env = TaskDayEnv(SMALL_OFFICE)
    if belief:
        forecast = env.planner.forecast
        env.use_planner(TimeDependentPlanner(env.world, forecast, belief=EdgeBelief(forecast)))
    rng = np.random.default_rng(0)
    checked = 0
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        while True:
            expected, mask = naive_task_observation(env)
            for key, value in expected.items():
                np.testing.assert_array_equal(obs[key], value, err_msg=key)
            np.testing.assert_array_equal(obs["action_mask"], mask)
            np.testing.assert_array_equal(info["action_mask"], mask)
            np.testing.assert_array_equal(info["open_tasks"], env.unwrapped._open)
            assert info["open_tasks"].dtype == np.bool_
            time, elapsed = naive_time_entries(env)
            np.testing.assert_array_equal(obs["time"], time)
            np.testing.assert_array_equal(obs["day_elapsed"], elapsed)
            checked += 1
            valid = np.flatnonzero(info["action_mask"])
            obs, _, terminated, truncated, info = env.step(int(rng.choice(valid)))
            if terminated or truncated:
                break
    assert checked > 20


def rollout_steps(env: TaskDayEnv, actions: np.random.Generator, seeds: range) -> list:
    """The step results of the current episode, then of an episode per seed in `seeds`."""
    results = []
    for seed in [None, *seeds]:
        if seed is not None:
            results.append(env.reset(seed=seed))
        while True:
            mask = env.action_masks()
            step = env.step(int(actions.choice(np.flatnonzero(mask))))
            results.append(step)
            if step[2] or step[3]:
                break
    return results


@pytest.mark.parametrize("how", sorted(COPIES))
def test_a_copy_made_mid_episode_steps_as_the_original_through_new_days(how):
    env = TaskDayEnv(SMALL_OFFICE)
    env.reset(seed=0)
    env.step(int(np.flatnonzero(env.action_masks())[0]))
    twin = COPIES[how](env)
    with no_hang(120):
        copied = rollout_steps(twin, np.random.default_rng(1), range(1, 6))
    original = rollout_steps(env, np.random.default_rng(1), range(1, 6))
    assert len(original) > 10
    assert_same_results(copied, original)


def test_a_trip_kernel_reading_stale_truth_arrays_raises_instead_of_spinning():
    env = TaskDayEnv(SMALL_OFFICE)
    env.reset(seed=0)
    env.truth.forget(0)
    env.truth.filled = env.truth.filled.copy()  # the kernel's state still reads the old flags
    task = int(np.flatnonzero(env.action_masks()[:-1])[0])
    with no_hang(60), pytest.raises(RuntimeError, match="truth chunk"):
        env.step(task)


def seeded_day(env: TaskDayEnv, seed: int, predraw: bool) -> list:
    """The reset and steps of the day of a seeded reset, random valid actions. With
    `predraw` the truth of the whole day is drawn right after the reset, chunk by chunk in
    time order as the day would ask for them, so that no step stops for a draw."""
    results = [env.reset(seed=seed)]
    if predraw:
        last_cell = env.clock.count - 1
        first, last = (min(env.clock.cell(t), last_cell) // CHUNK_CELLS for t in (
            env.unwrapped._start, env.unwrapped._day_end
        ))  # fmt: skip
        for chunk in range(first, last + 1):
            env.truth.fill(0, chunk, env.np_random)
    else:
        assert not env.truth.filled.any()
    actions = np.random.default_rng(seed)
    while True:
        step = env.step(int(actions.choice(np.flatnonzero(env.action_masks()))))
        results.append(step)
        if step[2] or step[3]:
            return results


@pytest.mark.parametrize("belief", [False, True])
def test_a_step_stopped_for_a_truth_draw_goes_on_as_if_the_truth_was_drawn_before(belief):
    lazy, predrawn = TaskDayEnv(SMALL_OFFICE), TaskDayEnv(SMALL_OFFICE)
    if belief:
        for env in (lazy, predrawn):
            forecast = env.planner.forecast
            env.use_planner(TimeDependentPlanner(env.world, forecast, belief=EdgeBelief(forecast)))
    trips = 0
    for seed in range(6):
        day = seeded_day(lazy, seed, predraw=False)
        assert_same_results(day, seeded_day(predrawn, seed, predraw=True))
        trips += len(day[-1][4]["attempts"]) > 0
    assert trips >= 3 and lazy.truth.filled.any()


def test_the_tasks_of_a_day_stay_as_they_were_after_the_next_reset():
    env = TaskDayEnv(SMALL_OFFICE)
    _, info = env.reset(seed=0)
    tasks = env.tasks
    _, next_info = env.reset(seed=1)
    assert next_info["tasks"] != info["tasks"]
    assert tasks.as_dicts() == info["tasks"]
    assert env.tasks.as_dicts() == next_info["tasks"]
