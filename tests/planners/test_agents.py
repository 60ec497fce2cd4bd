"""Planners as agents: inside the registered TopoNav env and on a hand-stepped map."""

from __future__ import annotations

import gymnasium as gym
import networkx as nx
import numpy as np
import pytest

import chronoenv.envs  # noqa: F401  (registers the envs)
from chronoenv.forecast import Forecast
from chronoenv.timegrid import TimeGrid
from planners.agents import NavigationAgent, PlacementAgent, RouteFollower, SearchAgent
from planners.oracle import oracle_planner
from planners.placement import GreedyPlacement
from planners.search import SearchPolicy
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
        NavigationAgent(TimeDependentPlanner(world, env.unwrapped.forecast)),
        NavigationAgent(static_planner(world)),
        NavigationAgent(oracle_planner(world)),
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
    agent = NavigationAgent(planner)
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
    follower = RouteFollower(line_planner())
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
    agent = NavigationAgent(TimeDependentPlanner(graph, forecast), goal="b")
    assert agent.act({"node": 0}, {"sim_time": 30.0, "action_mask": np.ones(2)}) == 1
    assert agent.act({"node": 0}, {"sim_time": 60.0, "action_mask": np.ones(2)}) == 0
    # a non-dict observation: the node comes from info
    assert agent.act(np.zeros(3), {"node": 0, "sim_time": 60.0, "action_mask": np.ones(2)}) == 0
    with pytest.raises(ValueError, match="node"):
        agent.act(np.zeros(3), {"sim_time": 60.0, "action_mask": np.ones(2)})


def step_on(planner: TimeDependentPlanner, node: int, action: int, t: float) -> tuple[int, float]:
    """A deterministic stand-in env: an edge action moves along it, the last action waits."""
    arrays = planner.arrays
    if action < arrays.out_degree[node]:
        slot = arrays.indptr[node] + action
        return int(arrays.targets[slot]), t + float(planner.tables.cost[0, slot])
    return node, t + 60.0


def star_with_people(people) -> tuple[TimeDependentPlanner, Forecast]:
    graph = nx.DiGraph()
    for leaf, _ in zip("ABC", people[1:], strict=True):
        graph.add_edge("hub", leaf)
        graph.add_edge(leaf, "hub")
    m = graph.number_of_edges()
    forecast = Forecast(
        TimeGrid(0.0, 3600.0, 1),
        np.ones((m, 1)),
        np.full((m, 1), 10.0),
        np.array(people, dtype=float)[:, None],
        "people",
    )
    return TimeDependentPlanner(graph, forecast), forecast


def test_search_agent_visits_the_places_in_the_planned_order():
    planner, forecast = star_with_people([0.0, 1.0, 3.0, 2.0])  # hub, A, B, C
    policy = SearchPolicy(planner, forecast)
    agent = SearchAgent(policy, ["A", "B", "C"])
    node, t, visited = 0, 0.0, []
    for _ in range(20):
        mask = np.ones(planner.arrays.out_degree.max() + 1)
        action = agent.act({"node": node}, {"sim_time": t, "action_mask": mask})
        node, t = step_on(planner, node, action, t)
        if planner.arrays.nodes[node] != "hub" and node not in visited:
            visited.append(node)
    assert [planner.arrays.nodes[v] for v in visited] == ["B", "C", "A"]
    agent.reset()
    assert agent.remaining is None


def test_placement_agent_goes_to_the_chosen_place_and_stays():
    planner, forecast = star_with_people([0.0, 1.0, 3.0, 2.0])
    agent = PlacementAgent(GreedyPlacement(forecast), planner)
    node, t = 1, 0.0  # at A; the most people are at B
    for _ in range(5):
        mask = np.ones(planner.arrays.out_degree.max() + 1)
        action = agent.act({"node": node}, {"sim_time": t, "action_mask": mask})
        node, t = step_on(planner, node, action, t)
    assert planner.arrays.nodes[node] == "B"
