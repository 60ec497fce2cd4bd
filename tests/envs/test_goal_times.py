"""The time-to-goal tables of TopoNav against one plain search per action."""

from __future__ import annotations

import numpy as np

from chronoenv.envs.goal_times import GoalTimes
from chronoenv.envs.topo_nav import TopoNavEnv
from planners.td_dijkstra import NO_GOAL, arrivals_of_values

# Doors closed for hours at a time, so many planned routes wait before they leave.
CONFIG = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}


def searched_seconds(plan, u, t, g):
    """(node seconds, seconds per action) to goal g from u at t, by the definition: one
    search from u at t; per slot, leave now, then a search from its target; for the wait
    action, a search from u after the wait."""
    graph = plan.graph
    n_nodes = graph.indptr.shape[0] - 1

    def arrive(source, start):
        if source == g:
            return start
        arrival, via = np.empty(n_nodes), np.empty(n_nodes, dtype=np.int64)
        arrivals_of_values(tuple(graph), source, start, NO_GOAL, arrival, via)
        return arrival[g]

    b = min(max(int((t - graph.grid_start) // graph.step), 0), graph.cost.shape[0] - 1)
    slots = range(graph.indptr[u], graph.indptr[u + 1])
    actions = [arrive(graph.targets[s], t + graph.cost[b, s]) - t for s in slots]
    return arrive(u, t) - t, actions, arrive(u, t + plan.wait) - t


def test_goal_seconds_equal_one_search_per_action_on_a_world_with_doors():
    env = TopoNavEnv(CONFIG)
    clock = env.clock
    goal_times = GoalTimes(
        env.goal_times.planner, env.layout.mask, env.settings.wait_seconds, env.settings.time_budget
    )
    plan = goal_times.plan
    rng = np.random.default_rng(0)
    n_nodes = env.layout.n_nodes
    waited = 0
    for _ in range(3000):
        u, g = rng.integers(0, n_nodes, 2)
        t = rng.uniform(clock.start, clock.end)
        goal_times.observe(int(u), t, int(g), 0.0)
        node, slots, wait = searched_seconds(plan, u, t, g)
        if u == g:
            np.testing.assert_array_equal(goal_times.seconds.action[0], 0.0)
            continue
        assert goal_times.seconds.node[0] == node
        row = goal_times.seconds.action[0]
        np.testing.assert_array_equal(row[: len(slots)], slots)
        assert np.all(np.isinf(row[len(slots) : -1]))
        assert row[-1] == wait
        waited += bool(np.isfinite(node) and min(slots, default=np.inf) > node)
    assert waited > 100  # routes that wait at their start were among the cases


def test_a_pickled_goal_times_observes_as_the_original():
    import pickle

    env = TopoNavEnv(CONFIG)
    original = env.goal_times
    copy = pickle.loads(pickle.dumps(original))
    rng = np.random.default_rng(1)
    for _ in range(200):
        u, g = (int(x) for x in rng.integers(0, env.layout.n_nodes, 2))
        t, stay = rng.uniform(env.clock.start, env.clock.end), rng.uniform(0, 100)
        original.observe(u, t, g, stay)
        copy.observe(u, t, g, stay)
        for mine, theirs in zip(
            [*original.seconds, *original.features, original.stay],
            [*copy.seconds, *copy.features, copy.stay],
            strict=True,
        ):
            np.testing.assert_array_equal(mine, theirs)
