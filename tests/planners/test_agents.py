"""Planners as agents: inside the registered TopoNav env and on a hand-stepped map."""

from __future__ import annotations

import gymnasium as gym
import networkx as nx
import numpy as np
import pytest

import chronoenv.envs  # noqa: F401  (registers the envs)
import planners.agents as planner_agents
from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeGrid
from planners.oracle import oracle_planner
from planners.placement import GreedyPlacement, RandomPlacement, ShiftPlanner, travel_matrix
from planners.search_order import SearchPolicy
from planners.static import static_planner
from planners.td_dijkstra import TimeDependentPlanner


@pytest.fixture(scope="module")
def env():
    env = gym.make("chronoenv/TopoNav-v0", config={"predictor": "none"})
    yield env
    env.close()


def run_episode(env, agent, seed, options=None):
    obs, info = env.reset(seed=seed, options=options)
    actions, done = [], False
    while not done:
        action = agent.act(obs, info)
        assert info["action_mask"][action], "the agent took a masked action"
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return terminated, actions, info


def test_navigation_agents_reach_daytime_goals_without_masked_actions(env):
    world = env.unwrapped.world
    agents = [
        planner_agents.NavigationAgent(TimeDependentPlanner(world, env.unwrapped.forecast)),
        planner_agents.NavigationAgent(static_planner(world)),
        planner_agents.NavigationAgent(oracle_planner(world)),
    ]
    rng = np.random.default_rng(0)
    for seed in range(8):
        start = float(world.split_time + rng.integers(0, 5) * 86400 + rng.uniform(10, 15) * 3600)
        a, b = (world.nodes[int(i)] for i in rng.choice(len(world.nodes), 2, replace=False))
        options = {"start_time": start, "start_node": a, "goal": b}
        for agent in agents:
            reached, _, info = run_episode(env, agent, seed, options)
            assert reached, (a, b, info)


def test_the_agent_takes_the_planned_first_leg(env):
    world = env.unwrapped.world
    planner = TimeDependentPlanner(world, env.unwrapped.forecast)
    agent = planner_agents.NavigationAgent(planner)
    start = float(world.split_time + 86400 + 11 * 3600)
    obs, info = env.reset(
        seed=0, options={"start_time": start, "start_node": "Room0", "goal": "Room7"}
    )
    leg = planner.plan("Room0", "Room7", start).legs[0]
    action = agent.act(obs, info)
    assert action == (leg.action if leg.depart <= start else len(info["action_mask"]) - 1)
    # The action is the edge's position among the node's successors in the world's graph.
    successors = list(world.graph.successors("Room0"))
    assert world.edges[leg.edge] == ("Room0", successors[leg.action])


def line_planner() -> TimeDependentPlanner:
    """a -> b -> c (10 s each) and a -> c (100 s); edge order ab, ac, bc."""
    graph = nx.DiGraph([("a", "b"), ("a", "c"), ("b", "c")])
    forecast = Forecast(
        TimeGrid(0.0, 60.0, 1), np.ones((3, 1)), np.array([[10.0], [100.0], [10.0]]), None, "x"
    )
    return TimeDependentPlanner(graph, forecast)


def test_a_masked_planned_action_falls_back_to_the_best_valid_one():
    follower = planner_agents.RouteFollower(line_planner())
    # a's actions: 0 -> b, 1 -> c, 2 = wait
    assert follower.action_towards(0, 2, 0.0, [1, 1, 1]) == 0
    assert follower.action_towards(0, 2, 0.0, [0, 1, 1]) == 1
    assert follower.action_towards(0, 2, 0.0, [0, 0, 1]) == 2
    assert follower.action_towards(2, 2, 0.0, [1, 1, 0]) == 0  # at the target, wait masked
    with pytest.raises(ValueError, match="allows no action"):
        follower.action_towards(2, 2, 0.0, [0, 0, 0])


def test_the_agent_waits_when_the_plan_waits():
    graph = nx.DiGraph([("a", "b")])
    # closed for the first minute, then 5 s
    forecast = Forecast(
        TimeGrid(0.0, 60.0, 2), np.array([[0.0, 1.0]]), np.full((1, 2), 5.0), None, "x"
    )
    agent = planner_agents.NavigationAgent(TimeDependentPlanner(graph, forecast), goal="b")
    assert agent.act({"node": 0}, {"sim_time": 30.0, "action_mask": np.ones(2)}) == 1
    assert agent.act({"node": 0}, {"sim_time": 60.0, "action_mask": np.ones(2)}) == 0
    # a non-dict observation: the node comes from info
    assert agent.act(np.zeros(3), {"node": 0, "sim_time": 60.0, "action_mask": np.ones(2)}) == 0
    with pytest.raises(ValueError, match="node"):
        agent.act(np.zeros(3), {"sim_time": 60.0, "action_mask": np.ones(2)})


def place_env(env_id: str, module: str, config: dict):
    pytest.importorskip(module)
    return gym.make(env_id, config=config)


def run_place_episode(env, agent, seed):
    obs, info = env.reset(seed=seed)
    done, total = False, 0.0
    while not done:
        action = agent.act(obs, info)
        assert info["action_mask"][action], "the agent took a masked action"
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        done = terminated or truncated
    return total, terminated


def test_terminal_and_shift_agents_in_the_info_terminal_env():
    env = place_env(
        "chronoenv/InfoTerminal-v0", "chronoenv.envs.info_terminal", {"predictor": "oracle"}
    )
    world, forecast = env.unwrapped.world, env.unwrapped.forecast
    slot, n_slots = 1800.0, 20  # the env's defaults: 30-minute slots over a 10-hour shift
    travel = travel_matrix(static_planner(world), world.split_time)
    agents = {
        "greedy": planner_agents.TerminalAgent(GreedyPlacement(forecast, window=slot)),
        "shift": planner_agents.ShiftAgent(ShiftPlanner(forecast, travel, slot, 1 / 600), n_slots),
        "stay": planner_agents.TerminalAgent(RandomPlacement([0], np.random.default_rng(0))),
    }
    totals = {
        name: [run_place_episode(env, agent, seed)[0] for seed in range(4)]
        for name, agent in agents.items()
    }
    # Knowing where people will be pays: both beat a terminal parked at node 0.
    assert np.mean(totals["greedy"]) > np.mean(totals["stay"])
    assert np.mean(totals["shift"]) > np.mean(totals["stay"])
    env.close()


def test_search_agent_in_the_person_search_env():
    env = place_env(
        "chronoenv/PersonSearch-v0", "chronoenv.envs.person_search", {"predictor": "oracle"}
    )
    world, forecast = env.unwrapped.world, env.unwrapped.forecast
    agent = planner_agents.SearchAgent(SearchPolicy(static_planner(world), forecast))
    found = [run_place_episode(env, agent, seed)[1] for seed in range(6)]
    # Believing the truth's presence, the person is found in every episode.
    assert all(found)
    env.close()


def test_place_agents_replace_a_masked_place():
    assert planner_agents.PlaceAgent.valid_place(2, 0, [1, 1, 0]) == 0
    assert planner_agents.PlaceAgent.valid_place(2, 0, [0, 1, 0]) == 1
    assert planner_agents.PlaceAgent.valid_place(1, 0, [0, 1, 0]) == 1
