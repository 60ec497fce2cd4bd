"""PersonSearch on a tiny world with a person whose whereabouts are known; the synthetic person."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from guards import COPIES

from chronoenv.core.processes import GriddedTraversal, GridTable
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.envs.person_search import PersonSearchEnv, fill_search_floats
from chronoenv.envs.place_env import scalar_bin
from tests.envs.test_info_terminal import assert_a_copy_steps_as_the_original

DAY, HOUR = 86400.0, 3600.0
SPLIT = MONDAY_ORIGIN + DAY  # act part: Tuesday
NINE, TEN, ELEVEN = SPLIT + 9 * HOUR, SPLIT + 10 * HOUR, SPLIT + 11 * HOUR


def person_world() -> World:
    """A - B - C both ways, 20 s per edge; the person is at C 09:00-10:00 and at B
    10:00-11:00 on both days, away otherwise."""
    graph = nx.DiGraph()
    for name, x in (("A", 0.0), ("B", 10.0), ("C", 20.0)):
        graph.add_node(name, pos=(x, 0.0))
    for u, v in (("A", "B"), ("B", "A"), ("B", "C"), ("C", "B")):
        graph.add_edge(u, v, length=10.0)
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    hour = (clock.times % DAY) / HOUR
    presence = np.zeros((3, clock.count))
    presence[2, (hour >= 9) & (hour < 10)] = 1.0
    presence[1, (hour >= 10) & (hour < 11)] = 1.0
    duration = np.full((4, clock.count), 20.0)
    no_attempts = (np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0, bool))
    traversal = GriddedTraversal(clock, np.ones_like(duration), duration, no_attempts, 0.0)
    return World(
        graph, (clock.start, clock.end), SPLIT, traversal, people=GridTable(clock, presence)
    )


WORLD = person_world()
A, B, C = (WORLD.node_index[n] for n in "ABC")


def env_at(t, node="A", **config):
    env = PersonSearchEnv({"world": WORLD, "predictor": "oracle", **config})
    return env, env.reset(seed=0, options={"start_time": t, "start_node": node})


def test_visiting_the_persons_place_finds_them_and_costs_travel_and_look():
    env, _ = env_at(NINE)
    obs, reward, terminated, truncated, info = env.step(C)  # A -> B -> C: 40 s
    assert terminated and not truncated and info["found"]
    assert obs["node"] == C
    assert info["duration"] == 40.0 + 30.0
    assert reward == pytest.approx(-70.0 / 60)


def test_a_wrong_place_costs_time_and_the_search_goes_on():
    env, _ = env_at(TEN)
    _, reward, terminated, truncated, info = env.step(C)  # they are at B now
    assert not (terminated or truncated or info["found"])
    assert reward == pytest.approx(-70.0 / 60)
    _, reward, terminated, _, info = env.step(B)
    assert terminated and info["sim_time"] == TEN + 70.0 + 20.0 + 30.0


def test_looking_where_the_robot_stands_takes_only_the_look():
    env, _ = env_at(NINE + 1800.0, node="C")
    _, reward, terminated, _, info = env.step(C)
    assert terminated and info["duration"] == 30.0
    assert reward == pytest.approx(-0.5)


def test_budget_truncates_a_fruitless_search():
    env, _ = env_at(NINE, time_budget=100.0)
    ends = [env.step(A)[2:4] for _ in range(4)]  # looks at A at 30, 60, 90, 120 s
    assert ends == [(False, False)] * 3 + [(False, True)]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(A)


def test_observation_shows_forecast_presence_travel_and_time_since_each_visit():
    env, (obs, _) = env_at(NINE)
    np.testing.assert_allclose(obs["presence"], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(obs["travel"], [0.0, 20 / 3600, 40 / 3600], atol=1e-7)
    np.testing.assert_array_equal(obs["since_visit"], [1.0, 1.0, 1.0])
    obs = env.step(A)[0]
    np.testing.assert_allclose(obs["since_visit"], [30 / 3600, 1.0, 1.0], atol=1e-7)
    assert env.observation_space.contains(obs)


def test_drawn_starts_are_times_when_someone_is_present():
    env = PersonSearchEnv({"world": WORLD, "predictor": "none"})
    for seed in range(20):
        _, info = env.reset(seed=seed)
        assert NINE <= info["sim_time"] < ELEVEN


def test_bad_options_and_config_raise():
    env = PersonSearchEnv({"world": WORLD, "predictor": "none"})
    with pytest.raises(ValueError, match="outside the act part"):
        env.reset(options={"start_time": SPLIT - 1.0})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"goal": "A"})
    with pytest.raises(ValueError, match="look_seconds"):
        PersonSearchEnv({"world": WORLD, "predictor": "none", "look_seconds": 0})
    with pytest.raises(ValueError, match="no act-part time with someone present"):
        PersonSearchEnv({"world": WORLD, "predictor": "none", "time_budget": 15.5 * HOUR})


def test_default_world_is_the_synthetic_office_with_a_synthetic_person():
    config = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}
    env = PersonSearchEnv({**config, "person_seed": 2})
    assert env.world.name.endswith("+ person(seed=2)")
    assert env.world.people_table.values.sum(axis=0).max() == 1.0
    with pytest.raises(ValueError, match="person_seed"):
        PersonSearchEnv({**config, "person_seed": "two"})


def test_render_returns_an_rgb_frame():
    env = PersonSearchEnv({"world": WORLD, "predictor": "none"}, render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (360, 480, 3)


def test_scalar_bin_is_the_grids_index():
    grid = TimeGrid(1000.0, 900.0, 7)
    times = np.concatenate(
        [np.random.default_rng(0).uniform(0.0, 8000.0, 300), 1000.0 + 900.0 * np.arange(8)]
    )
    for t in times.tolist():
        assert scalar_bin(grid, t, clip=True) == grid.index(t, clip=True)
        if grid.start <= t < grid.end:
            assert scalar_bin(grid, t, clip=False) == grid.index(t)
        else:
            with pytest.raises(ValueError, match="outside the grid"):
                scalar_bin(grid, t, clip=False)


def test_search_floats_are_the_rows_and_since_visit_over_the_budget_capped_at_one():
    rng = np.random.default_rng(3)
    budget, t = 3600.0, 1.7e9 + 0.3
    # never, just now, inside the budget, exactly the budget ago, longer ago, random
    last = [-np.inf, t, t - 12.34, t - budget, t - 5 * budget, *(t - rng.uniform(0, 4e3, 40))]
    last = np.array(last)
    time = rng.uniform(-1, 1, (6, 4)).astype(np.float32)
    presence = rng.random((9, last.size)).astype(np.float32)
    travel = rng.random((last.size, last.size)).astype(np.float32)
    floats = np.full(4 + 3 * last.size, np.nan, np.float32)
    fill_search_floats(floats, time, 5, presence, 2, travel, 7, last, t, budget)
    since = np.minimum((t - last) / budget, 1.0)
    naive = np.concatenate([time[5], presence[2], travel[7], since]).astype(np.float32)
    np.testing.assert_array_equal(floats, naive)


@pytest.mark.parametrize("how", sorted(COPIES))
def test_a_copy_made_mid_episode_steps_as_the_original_through_resets(how):
    env = PersonSearchEnv({"world": WORLD, "predictor": "oracle", "person_seed": 1})
    assert_a_copy_steps_as_the_original(env, how)
