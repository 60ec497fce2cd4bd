"""Person search: the greedy order and expected time to find by hand, brute force over orders
on a tiny map, and the oracle as a lower bound on the truth."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.forecast import Forecast, build_forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.synthetic import synthetic_world
from planners.oracle import oracle_planner, truth_forecast
from planners.search_order import (
    SearchPlan,
    SearchPolicy,
    expected_time_to_find,
    oracle_search_policy,
    presence_distribution,
    retime_search,
    static_search_policy,
)
from planners.td_dijkstra import TimeDependentPlanner
from predictors import Hist


def star(lengths: dict[str, float]) -> nx.DiGraph:
    graph = nx.DiGraph()
    for leaf in lengths:
        graph.add_edge("hub", leaf)
        graph.add_edge(leaf, "hub")
    return graph


def star_policy(lengths: dict[str, float], people: list[float]) -> SearchPolicy:
    """Hub + leaves, each spoke `lengths[leaf]` seconds each way; people per node (hub first)."""
    graph = star(lengths)
    durations = [[lengths[v if u == "hub" else u]] for u, v in graph.edges]
    grid = TimeGrid(0.0, 100.0, 1)
    ones = np.ones((len(durations), 1))
    order = list(graph.nodes)
    per_node = {"hub": people[0], **dict(zip(lengths, people[1:], strict=True))}
    table = np.array([[per_node[n]] for n in order])
    forecast = Forecast(grid, ones, np.array(durations, dtype=float), table, "hand")
    return SearchPolicy(TimeDependentPlanner(graph, forecast), forecast)


def test_greedy_order_and_expected_time_by_hand():
    # A is 10 s from the hub, B 20 s. q = (0.2, 0.8): ratios 0.02 and 0.04 -> B first (20 s),
    # then back through the hub to A (20 + 10 s).
    policy = star_policy({"A": 10.0, "B": 20.0}, [0.0, 1.0, 4.0])
    plan = policy.plan("hub", 0.0, ["A", "B"])
    names = [policy.planner.arrays.nodes[p] for p in plan.places]
    assert names == ["B", "A"] and plan.arrivals == pytest.approx((20.0, 50.0))
    forecast = policy.forecast
    assert plan.expected_time_to_find(forecast) == pytest.approx(0.8 * 20 + 0.2 * 50)
    # The other order would expect 0.2 * 10 + 0.8 * 40 = 34 s.
    reverse = SearchPlan(plan.start, 0.0, plan.places[::-1], (10.0, 40.0))
    assert reverse.expected_time_to_find(forecast) == pytest.approx(34.0)


def test_greedy_on_random_stars_follows_the_ratio_rule_with_star_arrivals():
    rng = np.random.default_rng(0)
    for _ in range(20):
        lengths = {f"L{i}": float(x) for i, x in enumerate(rng.uniform(1, 30, 4))}
        policy = star_policy(lengths, [0.0, *rng.uniform(0, 5, 4)])
        index = policy.planner.arrays.index_of_node
        spoke = {index(leaf): seconds for leaf, seconds in lengths.items()}
        places = list(spoke)
        q = dict(zip(places, presence_distribution(policy.forecast, places, 0.0), strict=True))
        plan = policy.plan("hub", 0.0, places)
        t, at, left = 0.0, None, set(places)
        for place, arrival in zip(plan.places, plan.arrivals, strict=True):
            back = spoke[at] if at is not None else 0.0
            # the chosen place has the best probability per travel time among those left
            ratio = {p: q[p] / (back + spoke[p]) for p in left}
            assert ratio[place] == pytest.approx(max(ratio.values()))
            t += back + spoke[place]
            assert arrival == pytest.approx(t)
            at = place
            left.remove(place)
        every = []
        for order in itertools.permutations(places):
            arrivals = np.cumsum(
                [spoke[order[0]]] + [spoke[a] + spoke[b] for a, b in itertools.pairwise(order)]
            )
            every.append(expected_time_to_find(arrivals, [q[p] for p in order], 0.0))
        assert min(every) - 1e-9 <= plan.expected_time_to_find(policy.forecast) <= max(every) + 1e-9


def test_presence_distribution_normalises_or_is_uniform():
    policy = star_policy({"A": 1.0, "B": 1.0, "C": 1.0}, [0.0, 1.0, 3.0, 0.0])
    np.testing.assert_allclose(
        presence_distribution(policy.forecast, [1, 2, 3], 0.0), [0.25, 0.75, 0]
    )
    nobody = star_policy({"A": 1.0, "B": 1.0}, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(presence_distribution(nobody.forecast, [1, 2], 0.0), [0.5, 0.5])
    with pytest.raises(ValueError, match="match"):
        expected_time_to_find([1.0, 2.0], [1.0], 0.0)
    with pytest.raises(ValueError, match="empty"):
        policy.plan("hub", 0.0, [])


def test_the_oracle_finds_the_person_first_on_the_truth():
    world = synthetic_world(seed=1, n_rooms=6, weeks=2, learn_weeks=1)
    truth = truth_forecast(world)
    on_truth = oracle_planner(world)
    forecast = build_forecast(world, Hist(24), TimeGrid(world.split_time, 900.0, 7 * 96))
    policies = {
        "oracle": oracle_search_policy(world),
        "static": static_search_policy(world),
        "hist": SearchPolicy(TimeDependentPlanner(world, forecast), forecast),
    }
    rooms = [world.index_of_node(f"Room{j}") for j in range(6)]
    rng = np.random.default_rng(0)
    found = {name: [] for name in policies}
    for t0 in world.split_time + rng.uniform(0, 6 * 86400, 60):
        times = {}
        for name, policy in policies.items():
            plan = retime_search(policy.plan("Corridor0", float(t0), rooms), on_truth)
            assert sorted(plan.places) == sorted(rooms)
            times[name] = plan.time_to_find(truth)
            found[name].append(times[name])
        for name in ("static", "hist"):
            assert times["oracle"] <= times[name] + 1e-6
        if np.isfinite(times["oracle"]):
            # straight to the nearest room with someone in it
            someone = [r for r in rooms if truth.people_at(r, float(t0)) > 0]
            nearest = min(on_truth.travel_time("Corridor0", r, float(t0)) for r in someone)
            assert times["oracle"] == pytest.approx(nearest)
    # Someone was found at least sometimes, and the bound is not vacuous.
    oracle, static = np.array(found["oracle"]), np.array(found["static"])
    finite = np.isfinite(oracle)
    assert finite.any() and (static[finite] > oracle[finite] + 1e-6).any()
