"""A world folder's `[tasks]` (start node, goal nodes, terminal nodes) is carried on the
World and honoured by every env and the compare tasks' episodes; config keys as keyword
arguments of `gym.make` for every registered env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from world_folders import write_office

import chronoenv
from chronoenv.core.world import TaskNodes, World
from chronoenv.data.world_folder import WorldFolderError
from chronoenv.envs import ENV_IDS, ENV_TASKS
from chronoenv.tasks.catalog import task_named

START = "Corridor 2"
GOALS = ("Office_1", "Office_5", "Corridor 8")
TERMINALS = ("Corridor 0", "Office_3")
TASKS_TOML = (
    f'\n[tasks]\nstart_node = "{START}"\n'
    f"goal_nodes = [{', '.join(map(repr, GOALS))}]\n"
    f"terminal_nodes = [{', '.join(map(repr, TERMINALS))}]\n"
).replace("'", '"')
STATIC = {"predictor": "static"}
RESETS = 25


@pytest.fixture(scope="module")
def office(tmp_path_factory):
    folder = write_office(tmp_path_factory.mktemp("office"), n_rooms=10, days=14)
    with (folder / "world.toml").open("a", encoding="utf-8") as toml:
        toml.write(TASKS_TOML)
    return folder


def make(env_id: str, office) -> gym.Env:
    return gym.make(env_id, config={"world": str(office), **STATIC})


def names(world: World, indices) -> set:
    return {world.nodes[int(i)] for i in np.atleast_1d(indices)}


def test_load_world_carries_the_task_settings(office, tmp_path):
    assert chronoenv.load_world(office).task_nodes == TaskNodes(START, GOALS, TERMINALS)
    plain = chronoenv.load_world(write_office(tmp_path, n_rooms=10, days=14))
    assert plain.task_nodes == TaskNodes()
    assert plain.task_node_indices("goal_nodes") is None


def test_an_empty_goal_list_names_the_key(tmp_path):
    folder = write_office(tmp_path, n_rooms=4, days=7, people=False)
    with (folder / "world.toml").open("a", encoding="utf-8") as toml:
        toml.write("\n[tasks]\ngoal_nodes = []\n")
    with pytest.raises(WorldFolderError, match="goal_nodes is empty"):
        chronoenv.load_world(folder)


def test_a_world_refuses_task_nodes_off_its_map(office):
    world = chronoenv.load_world(office)
    with pytest.raises(ValueError, match="terminal_nodes holds 'Lobby'"):
        World(
            world.graph,
            world.span,
            world.split_time,
            world.traversal,
            task_nodes=TaskNodes(terminal_nodes=("Lobby",)),
        )


GOALS_DRAWN = {  # the goal nodes (indices) of a reset's episode
    "chronoenv/TopoNav-v0": lambda obs, info: [obs["goal"]],
    "chronoenv/TaskDay-v0": lambda obs, info: [task["node"] for task in info["tasks"]],
}


@pytest.mark.parametrize("env_id", GOALS_DRAWN)
def test_episodes_start_at_the_start_node_with_goals_among_the_goal_nodes(office, env_id):
    env = make(env_id, office)
    world = env.unwrapped.world
    starts, goals = set(), set()
    for seed in range(RESETS):
        obs, info = env.reset(seed=seed)
        starts |= names(world, obs["node"])
        goals |= names(world, GOALS_DRAWN[env_id](obs, info))
    assert starts == {START}
    assert goals == set(GOALS)  # 25 draws miss one of 3 goals with chance < 1e-4


def test_reset_options_override_the_start_and_goal(office):
    env = make("chronoenv/TopoNav-v0", office)
    world = env.unwrapped.world
    obs, _ = env.reset(seed=0, options={"start_node": "Office_9", "goal": "Corridor 3"})
    assert (world.nodes[obs["node"]], world.nodes[obs["goal"]]) == ("Office_9", "Corridor 3")


def test_the_vector_topo_nav_robots_start_and_aim_where_allowed(office):
    envs = gym.make_vec("chronoenv/TopoNav-v0", num_envs=8, world=str(office), **STATIC)
    obs, _ = envs.reset(seed=3)
    world = envs.unwrapped.world
    assert names(world, obs["node"]) == {START}
    assert names(world, obs["goal"]) <= set(GOALS)


def test_info_terminal_stands_only_at_terminal_nodes(office):
    env = make("chronoenv/InfoTerminal-v0", office)
    world = env.unwrapped.world
    for seed in range(RESETS):
        obs, info = env.reset(seed=seed)
        assert world.nodes[obs["node"]] in TERMINALS
        assert names(world, np.flatnonzero(info["action_mask"])) == set(TERMINALS)
    done, visited = False, set()
    rng = np.random.default_rng(0)
    while not done:  # every action, valid or not, leaves the robot at a terminal node
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(len(world.nodes))))
        visited.add(world.nodes[obs["node"]])
        done = terminated or truncated
    assert visited <= set(TERMINALS)


def test_person_search_starts_at_the_start_node(office):
    env = make("chronoenv/PersonSearch-v0", office)
    world = env.unwrapped.world
    starts = {world.nodes[env.reset(seed=seed)[0]["node"]] for seed in range(RESETS)}
    assert starts == {START}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_compare_episodes_keep_to_the_task_nodes(office, env_id):
    env = make(env_id, office)
    world, task = env.unwrapped.world, task_named(ENV_TASKS[env_id].name)
    episodes = task.draw_episodes(env, np.random.default_rng(0), 20, dict(task.settings))
    allowed_starts = set(TERMINALS) if env_id == "chronoenv/InfoTerminal-v0" else {START}
    assert {world.nodes[e["start_node"]] for e in episodes} <= allowed_starts
    assert {world.nodes[e["goal"]] for e in episodes if "goal" in e} <= set(GOALS)


def test_the_greedy_terminal_agent_picks_only_terminal_nodes(office):
    env = make("chronoenv/InfoTerminal-v0", office)
    task = task_named("terminal")
    agent = task.make_agent(env, "static", "greedy", dict(task.settings))
    assert names(env.unwrapped.world, agent.policy.candidates) == set(TERMINALS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_config_keys_as_keyword_arguments(office, env_id):
    by_keyword = gym.make(env_id, world=str(office), predictor="static", render_mode="rgb_array")
    by_config = make(env_id, office)
    assert by_keyword.unwrapped.config == by_config.unwrapped.config
    assert by_keyword.unwrapped.world is by_config.unwrapped.world
    mixed = gym.make(env_id, config={"world": str(office)}, predictor="static")
    assert mixed.unwrapped.config == by_config.unwrapped.config
    first, second = by_keyword.reset(seed=4)[0], by_config.reset(seed=4)[0]
    assert first.keys() == second.keys()
    for key in first:
        np.testing.assert_array_equal(first[key], second[key])
    check_env(by_keyword.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_key_given_both_ways_is_an_error_naming_it(office, env_id):
    with pytest.raises(ValueError, match="'predictor' is given both"):
        gym.make(env_id, config={"world": str(office), **STATIC}, predictor="hist")
    with pytest.raises(ValueError, match="unknown config key 'wrld'"):
        gym.make(env_id, wrld=str(office))
