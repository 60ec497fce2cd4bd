"""The oracle on hand-made truths, as a lower bound of every planner, and the static planner
against networkx on learn-part means computed here."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.forecast import build_forecast
from chronoenv.core.processes import Doors, GriddedTraversal, GridTable, NominalTraversal
from chronoenv.core.timegrid import MONDAY_ORIGIN, TimeGrid
from chronoenv.core.world import World
from planners.edge_costs import RetryCost
from planners.oracle import oracle_planner, truth_forecast, truth_grid
from planners.static import static_planner
from planners.td_dijkstra import TimeDependentPlanner
from predictors import Hist

T0 = MONDAY_ORIGIN
MINUTE, HOUR, DAY = 60.0, 3600.0, 86400.0


def door_world() -> World:
    """a -> b (30 s) through a door closed on the act day until 09:00; a -> c -> b (600 s
    each) around it. Every edge always succeeds otherwise.
    """
    graph = nx.DiGraph()
    for name, pos in (("a", (0, 0)), ("b", (5, 0)), ("c", (2, 4))):
        graph.add_node(name, pos=pos)
    graph.add_edge("a", "b")
    graph.add_edge("a", "c")
    graph.add_edge("c", "b")
    clock = TimeGrid(T0, MINUTE, 2 * 1440)
    open_ = np.ones((1, clock.count), dtype=bool)
    open_[0, 1440 : 1440 + 9 * 60] = False
    return World(
        graph,
        span=(clock.start, clock.end),
        split_time=T0 + DAY,
        traversal=NominalTraversal([30.0, 600.0, 600.0]),
        doors=Doors(GridTable(clock, open_), np.array([0, -1, -1])),
        name="door",
    )


def test_oracle_waits_for_the_door_or_goes_round_by_hand():
    world = door_world()
    oracle = oracle_planner(world)
    assert oracle.tables.grid == TimeGrid(T0 + DAY, MINUTE, 1440)
    nine = T0 + DAY + 9 * HOUR
    # 10 minutes before the door opens: waiting (630 s) beats going round (1200 s) and trying
    # the closed door (expected 30 / 0.01 = 3000 s).
    route = oracle.plan("a", "b", nine - 10 * MINUTE)
    assert route.nodes == [0, 1] and route.arrival == pytest.approx(nine + 30.0)
    assert route.waits == pytest.approx([10 * MINUTE])
    # An hour before: going round (1200 s) beats waiting (3630 s) and trying (3000 s).
    route = oracle.plan("a", "b", nine - HOUR)
    assert route.nodes == [0, 2, 1] and route.duration == pytest.approx(1200.0)
    # Once open, straight through.
    assert oracle.plan("a", "b", nine + 1.0).duration == pytest.approx(30.0)


def test_truth_grid_covers_whole_bins_of_the_act_part():
    world = door_world()
    assert truth_grid(world, 900.0) == TimeGrid(T0 + DAY, 900.0, 96)
    with pytest.raises(ValueError, match="step"):
        truth_grid(world, 2 * DAY)
    truth = truth_forecast(world, 3600.0)
    # The door is open for none of the first 9 hours and all of the rest.
    np.testing.assert_allclose(truth.success[0], np.r_[np.zeros(9), np.ones(15)])


def random_world(seed: int) -> World:
    """8 nodes on a ring with random chords (both ways), per-minute truth tables over two
    days (hourly success in {0, .5, .9, 1} and slowdowns), learn day 1, act day 2.
    """
    rng = np.random.default_rng(seed)
    n = 8
    graph = nx.DiGraph()
    positions = rng.uniform(0, 30, (n, 2))
    for i in range(n):
        graph.add_node(i, pos=tuple(positions[i]))
    pairs = {(i, (i + 1) % n) for i in range(n)}
    pairs |= {tuple(sorted(p)) for p in rng.integers(0, n, (6, 2)) if p[0] != p[1]}
    for u, v in sorted(pairs):
        length = float(np.linalg.norm(positions[u] - positions[v])) + 1.0
        graph.add_edge(u, v, length=length)
        graph.add_edge(v, u, length=length)
    edges = list(graph.edges)
    m = len(edges)
    clock = TimeGrid(T0, MINUTE, 2 * 1440)
    hours = clock.count // 60
    hourly_p = rng.choice([0.0, 0.5, 0.9, 1.0], (m, hours), p=[0.1, 0.2, 0.3, 0.4])
    hourly_slow = 1 + rng.uniform(0, 2, (m, hours))
    lengths = np.array([graph.edges[e]["length"] for e in edges])
    success = np.repeat(hourly_p, 60, axis=1)
    duration = (lengths / 0.5)[:, None] * np.repeat(hourly_slow, 60, axis=1)
    count = rng.poisson(100, m)
    attempt_edge = np.repeat(np.arange(m), count)
    attempt_time = rng.uniform(clock.start, clock.end, attempt_edge.size)
    b = clock.index(attempt_time)
    attempts = (
        attempt_edge,
        attempt_time,
        duration[attempt_edge, b],
        rng.random(attempt_edge.size) < success[attempt_edge, b],
    )
    return World(
        graph,
        span=(clock.start, clock.end),
        split_time=T0 + DAY,
        traversal=GriddedTraversal(clock, success, duration, attempts, 0.1),
        name=f"random({seed})",
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_planner_beats_the_oracle_on_the_truth(seed):
    world = random_world(seed)
    oracle = oracle_planner(world)
    act = TimeGrid(world.split_time, 900.0, 96)
    planners = [
        static_planner(world),
        TimeDependentPlanner(world, build_forecast(world, Hist(24), act)),
        TimeDependentPlanner(world, truth_forecast(world, 900.0)),  # the truth, coarser
        TimeDependentPlanner(world, truth_forecast(world), RetryCost("cvar", 0.9)),
    ]
    rng = np.random.default_rng(seed)
    n = len(world.nodes)
    beaten_somewhere = 0
    for _ in range(40):
        s, g = (int(x) for x in rng.choice(n, 2, replace=False))
        t0 = float(world.split_time + rng.uniform(0, 20 * HOUR))
        best = oracle.plan(s, g, t0).arrival
        assert best == pytest.approx(oracle.arrival_times(s, t0)[g])
        for planner in planners:
            on_truth = oracle.retime(planner.plan(s, g, t0))
            assert on_truth.nodes[-1] == g
            assert best <= on_truth.arrival + 1e-6  # unix times: ulp 2.4e-7 s
            beaten_somewhere += on_truth.arrival > best + 1e-6
    # The bound is not vacuous: the other planners lose time on some queries.
    assert beaten_somewhere > 0


def test_oracle_costs_are_the_worlds_expected_traversal():
    world = random_world(3)
    oracle = oracle_planner(world)
    rng = np.random.default_rng(0)
    edges = rng.integers(0, len(world.edges), 50)
    minutes = rng.integers(0, 1440, 50)
    times = world.split_time + MINUTE * minutes + 30.0
    p, d = world.expected_traversal(edges, times)
    slots = np.argsort(oracle.arrays.edge_of_slot)[edges]
    np.testing.assert_allclose(
        oracle.tables.cost[minutes, slots], d / np.maximum(p, 0.01), rtol=1e-12
    )


def test_static_planner_is_dijkstra_on_learn_part_mean_duration_over_success_rate():
    world = random_world(4)
    planner = static_planner(world)
    weighted = nx.DiGraph()
    for e, (u, v) in enumerate(world.edges):
        times, durations, success = world.edge_samples(e)
        assert times.size >= 10 and (times < world.split_time).all()
        weighted.add_edge(u, v, weight=durations.mean() / max(success.mean(), 0.01))
    t0 = world.split_time + 5 * HOUR
    for source in world.nodes:
        reference = nx.single_source_dijkstra_path_length(weighted, source)
        arrival = planner.arrival_times(source, t0)
        for node, seconds in reference.items():
            assert arrival[world.node_index[node]] - t0 == pytest.approx(seconds, abs=1e-6)
    # Static: the same plan at any time, never a wait.
    late = planner.plan(0, 5, t0 + 12 * HOUR)
    assert late.nodes == planner.plan(0, 5, t0).nodes and all(w == 0 for w in late.waits)
