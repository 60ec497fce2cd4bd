"""The within-episode edge belief: the posterior by hand, the planner reading it, and a door
that closes for good: the agent stops retrying it and detours."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.forecast import Forecast
from chronoenv.core.processes import Doors, GriddedTraversal, GridTable
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from chronoenv.envs.topo_nav import TopoNavEnv
from planners.agents import NavigationAgent
from planners.belief import EdgeBelief
from planners.td_dijkstra import TimeDependentPlanner, _fill_best_later

HOUR = 3600.0
SPLIT = MONDAY_ORIGIN + 24 * HOUR
TIMEOUT = 60.0


def door_world() -> World:
    """A -> B through a door (10 m) or round by C (A -> C -> B, 30 m each). The door is open
    all the learn day and closed for good from the act part on; failures take 60 s."""
    graph = nx.DiGraph()
    for name, pos in (("A", (0.0, 0.0)), ("B", (10.0, 0.0)), ("C", (5.0, 29.0))):
        graph.add_node(name, pos=pos)
    for u, v, length in (("A", "B", 10.0), ("A", "C", 30.0), ("C", "B", 30.0)):
        graph.add_edge(u, v, length=length)
        graph.add_edge(v, u, length=length)
    edges = list(graph.edges)
    clock = TimeGrid(MONDAY_ORIGIN, 60.0, 2 * 1440)
    lengths = np.array([graph.edges[e]["length"] for e in edges])
    duration = np.repeat((lengths / 0.5)[:, None], clock.count, axis=1)
    success = np.ones_like(duration)
    rng = np.random.default_rng(0)
    times = np.sort(rng.uniform(clock.start, SPLIT, 300))
    attempts = (
        np.repeat(np.arange(len(edges)), times.size),
        np.tile(times, len(edges)),
        np.tile(np.ones(times.size), len(edges)) * 20.0,
        np.ones(len(edges) * times.size, dtype=bool),
    )
    traversal = GriddedTraversal(clock, success, duration, attempts, 0.0, TIMEOUT)
    door = np.ones(clock.count, dtype=bool)
    door[1440:] = False
    of_edge = np.full(len(edges), -1)
    of_edge[[edges.index(("A", "B")), edges.index(("B", "A"))]] = 0
    doors = Doors(GridTable(clock, door[None, :]), of_edge)
    return World(graph, (clock.start, clock.end), SPLIT, traversal, doors=doors, name="door")


def open_door_forecast(world: World) -> Forecast:
    """A forecast that believes the door open (p 0.95) and every edge its nominal duration."""
    grid = TimeGrid(SPLIT, 900.0, 96)
    n = len(world.edges)
    duration = np.array([world.length(e) / 0.5 for e in range(n)])
    success = np.full((n, grid.count), 1.0)
    success[world.edge_index["A", "B"]] = 0.95
    return Forecast(grid, success, np.repeat(duration[:, None], grid.count, axis=1), None, "open")


def test_the_posterior_by_hand():
    world = door_world()
    forecast = open_door_forecast(world)
    belief = EdgeBelief(forecast, strength=2.0, memory=600.0)
    e = world.edge_index["A", "B"]
    t0 = SPLIT + 10.0
    np.testing.assert_allclose(belief.success(e, [t0]), [0.95])
    belief.observe(e, t0, False)
    belief.observe(e, t0 + 60.0, False)
    t = t0 + 120.0
    w1, w2 = math.exp(-120 / 600), math.exp(-60 / 600)
    expected = 2 * 0.95 / (2 + w1 + w2)
    np.testing.assert_allclose(belief.success(e, [t, t0 - 1.0]), [expected, 0.95])
    # The belief returns to the forecast as the attempts age; other edges are untouched.
    assert belief.success(e, [t0 + 10 * 3600])[0] == pytest.approx(0.95, abs=1e-6)
    np.testing.assert_allclose(belief.success(0 if e else 1, [t]), [1.0])
    belief.observe(e, t, True)
    w3 = 1.0
    np.testing.assert_allclose(
        belief.success(e, [t]), [(2 * 0.95 + w3) / (2 + w1 + w2 + w3)], rtol=1e-12
    )
    # The attempt duration at belief p: c + (p / f) (D - c), here D = 20 s and c = 60 s.
    timed = EdgeBelief(forecast, strength=2.0, memory=600.0, failure_duration=TIMEOUT)
    timed.observe(e, t0, False)
    p, duration = timed.edge_tables(e, [t0], 0.01)
    assert p[0] == pytest.approx(0.95 * 2 / 3)
    assert duration[0] == pytest.approx(TIMEOUT + 2 / 3 * (20.0 - TIMEOUT))
    assert belief.edge_tables(e, [t0], 0.01)[1][0] == 20.0  # no timeout: D as forecast
    belief.forget()
    np.testing.assert_allclose(belief.success(e, [t]), [0.95])
    with pytest.raises(ValueError, match="strength"):
        EdgeBelief(forecast, strength=0.0)
    with pytest.raises(ValueError, match="edge"):
        belief.observe(len(world.edges), t, False)


def test_a_planner_on_the_belief_reprices_the_tried_edge_only():
    world = door_world()
    forecast = open_door_forecast(world)
    belief = EdgeBelief(forecast, failure_duration=TIMEOUT)
    planner = TimeDependentPlanner(world, forecast, belief=belief)
    plain = TimeDependentPlanner(world, forecast)
    t = SPLIT + 100.0
    assert planner.plan("A", "B", t).nodes == plain.plan("A", "B", t).nodes == [0, 1]
    e = world.edge_index["A", "B"]
    for k in range(4):
        belief.observe(e, t + 60.0 * k, False)
    later = t + 240.0
    route = planner.plan("A", "B", later)
    assert [world.nodes[n] for n in route.nodes] == ["A", "C", "B"]
    # The suffix minima of the repriced table are those of a full recomputation.
    full = np.empty_like(planner.tables.cost)
    _fill_best_later(planner.tables.cost, planner.tables.bin_starts, full)
    np.testing.assert_array_equal(planner.tables.best_later, full)
    others = planner.arrays.edge_of_slot != e
    np.testing.assert_array_equal(planner.tables.cost[:, others], plain.tables.cost[:, others])
    assert (planner.tables.cost[:, ~others] >= plain.tables.cost[:, ~others]).all()
    # The shared planner of the same forecast is not changed; forgetting restores the plan.
    assert plain.plan("A", "B", later).nodes == [0, 1]
    belief.forget()
    assert planner.plan("A", "B", later).nodes == [0, 1]
    np.testing.assert_array_equal(planner.tables.cost, plain.tables.cost)
    np.testing.assert_array_equal(planner.tables.best_later, plain.tables.best_later)
    with pytest.raises(ValueError, match="belief"):
        TimeDependentPlanner(world, open_door_forecast(world), belief=belief)


def run(agent: NavigationAgent, env: TopoNavEnv, start: float) -> tuple[bool, list[str], float]:
    obs, info = env.reset(seed=0, options={"start_time": start, "start_node": "A", "goal": "B"})
    agent.forget()
    outcomes = []
    while True:
        obs, _, terminated, truncated, info = env.step(agent.act(obs, info))
        outcomes.append(info["outcome"])
        if terminated or truncated:
            return terminated, outcomes, info["sim_time"] - start


def test_a_door_closed_for_good_the_agent_stops_retrying_and_detours():
    world = door_world()
    env = TopoNavEnv({"world": world, "predictor": "none", "time_budget": 3600.0})
    forecast = open_door_forecast(world)
    start = SPLIT + 3600.0
    belief = EdgeBelief(forecast, failure_duration=TIMEOUT)
    learning = NavigationAgent(TimeDependentPlanner(world, forecast, belief=belief))
    reached, outcomes, seconds = run(learning, env, start)
    failures = outcomes.count("failed")
    assert reached and 1 <= failures <= 3 and outcomes[failures:] == ["moved", "moved"]
    assert seconds == pytest.approx(failures * TIMEOUT + 120.0)  # then round by C: 60 + 60 s
    # Without the belief the agent retries the door until the budget runs out.
    stubborn = NavigationAgent(TimeDependentPlanner(world, forecast))
    reached, outcomes, seconds = run(stubborn, env, start)
    assert not reached and set(outcomes) == {"failed"} and seconds >= 3600.0


def test_the_latest_attempt_is_the_latest_observed_time_until_forgotten():
    world = door_world()
    belief = EdgeBelief(open_door_forecast(world))
    assert belief.latest == -math.inf
    for edge, time in ((0, SPLIT + 50.0), (1, SPLIT + 90.0), (0, SPLIT + 70.0)):
        belief.observe(edge, time, True)
    assert belief.latest == SPLIT + 90.0  # the latest time, not the last observed
    belief.forget()
    assert belief.latest == -math.inf
