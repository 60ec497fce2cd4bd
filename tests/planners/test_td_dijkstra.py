"""The time-dependent planner against hand-computed routes, brute-force enumeration of routes
and waits, an explicit time-expanded graph, and networkx's Dijkstra on constant forecasts."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeGrid
from planners.edge_costs import RetryCost
from planners.graph_arrays import GraphArrays
from planners.td_dijkstra import TimeDependentPlanner

MIN_SUCCESS = 0.01


def forecast_of(success, duration, start=0.0, step=10.0) -> Forecast:
    success, duration = np.asarray(success, float), np.asarray(duration, float)
    return Forecast(TimeGrid(start, step, duration.shape[1]), success, duration, None, "test")


def triangle() -> nx.DiGraph:
    graph = nx.DiGraph()
    graph.add_edges_from([("a", "b"), ("a", "c"), ("b", "c")])  # edge order: ab, ac, bc
    return graph


# --- hand-computed cases ------------------------------------------------------------------------


def test_waits_for_a_cheaper_bin_when_that_arrives_earlier():
    # a->b 5 s always; a->c 30 s always; b->c 30 s until t = 20, then 1 s.
    duration = [[5, 5, 5], [30, 30, 30], [30, 30, 1]]
    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 3)), duration))
    route = planner.plan("a", "c", 0.0)
    assert route.nodes == [0, 1, 2]
    assert route.arrival == pytest.approx(21.0)
    assert route.waits == pytest.approx([0.0, 15.0])
    assert [leg.depart for leg in route.legs] == pytest.approx([0.0, 20.0])
    # Ready at b only at 25, the cheap bin is reached without waiting.
    assert planner.plan("b", "c", 25.0).arrival == pytest.approx(26.0)
    # Without the wait the direct edge (arrival 30) would have been better than via b (35).
    assert planner.travel_time("a", "c", 0.0) == pytest.approx(21.0)


def test_expected_time_with_retries_prices_an_unreliable_edge():
    # a->c: 10 s but succeeds half the time (expected 20 s); a->b->c: 8 + 8 = 16 s, reliable.
    success = [[1.0], [0.5], [1.0]]
    duration = [[8.0], [10.0], [8.0]]
    planner = TimeDependentPlanner(triangle(), forecast_of(success, duration))
    route = planner.plan("a", "c", 100.0)
    assert route.nodes == [0, 1, 2] and route.duration == pytest.approx(16.0)


def test_a_closed_door_costs_duration_over_the_floor_so_the_planner_waits():
    graph = nx.DiGraph([("a", "b")])
    # closed (p = 0) in the first bin, open after t = 60
    planner = TimeDependentPlanner(graph, forecast_of([[0.0, 1.0]], [[4.0, 4.0]], step=60.0))
    assert planner.plan("a", "b", 0.0).arrival == pytest.approx(64.0)
    assert planner.plan("a", "b", 59.0).waits == pytest.approx([1.0])
    # Had the door stayed closed, one "attempt" would cost 4 / 0.01 = 400 s.
    closed = TimeDependentPlanner(graph, forecast_of([[0.0]], [[4.0]]))
    assert closed.plan("a", "b", 0.0).duration == pytest.approx(4.0 / MIN_SUCCESS)


def test_times_outside_the_grid_take_the_first_or_last_bin():
    graph = nx.DiGraph([("a", "b")])
    planner = TimeDependentPlanner(graph, forecast_of([[1.0, 1.0]], [[7.0, 3.0]], start=100.0))
    assert planner.plan("a", "b", 0.0).arrival == pytest.approx(7.0)  # bin 0's cost
    assert planner.plan("a", "b", 108.0).arrival == pytest.approx(113.0)  # waits for bin 1
    assert planner.plan("a", "b", 1e6).duration == pytest.approx(3.0)


def test_route_to_itself_is_empty_and_unreachable_goal_raises():
    graph = nx.DiGraph([("a", "b")])
    graph.add_node("c")
    # Forecast rows follow the graph's edge order: one edge.
    planner = TimeDependentPlanner(graph, forecast_of([[1.0]], [[2.0]]))
    route = planner.plan("a", "a", 5.0)
    assert route.legs == () and route.arrival == 5.0
    with pytest.raises(ValueError, match="not reachable"):
        planner.plan("a", "c", 0.0)
    assert np.isinf(planner.arrival_times("a", 0.0)[2])


def test_bad_inputs_raise_clear_errors():
    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 1)), np.ones((3, 1))))
    with pytest.raises(ValueError, match="unknown node"):
        planner.plan("a", "z", 0.0)
    with pytest.raises(ValueError, match="start_time"):
        planner.plan("a", "c", float("nan"))
    with pytest.raises(ValueError, match="2 edges but the map has 3"):
        TimeDependentPlanner(triangle(), forecast_of(np.ones((2, 1)), np.ones((2, 1))))


def test_leg_actions_are_positions_among_the_successors():
    graph = nx.DiGraph([("a", "b"), ("a", "c"), ("a", "d"), ("d", "c")])
    planner = TimeDependentPlanner(graph, forecast_of(np.ones((4, 1)), [[5.0], [50.0], [1], [1]]))
    arrays = GraphArrays.from_graph(graph)
    route = planner.plan("a", "c", 0.0)
    successors = list(graph.successors("a"))
    first = route.legs[0]
    assert successors[first.action] == "d"
    assert list(graph.edges)[first.edge] == ("a", "d")
    assert arrays.sources[first.slot] == 0 and arrays.targets[first.slot] == 3
    assert first.slot == arrays.indptr[0] + first.action


# --- brute force on small random graphs -----------------------------------------------------------


def naive_cost(success, duration, grid: TimeGrid, e: int, t: float) -> float:
    b = min(max(math.floor((t - grid.start) / grid.step), 0), grid.count - 1)
    return duration[e][b] / max(success[e][b], MIN_SUCCESS)


def brute_force_arrival(edges, success, duration, grid, source, goal, t0) -> float:
    """Every simple path, and at every node every departure worth trying: at once or at the
    start of any later bin (inside a bin, a later departure only arrives later)."""
    best = math.inf

    def walk(node, t, visited):
        nonlocal best
        if node == goal:
            best = min(best, t)
            return
        for e, (u, v) in enumerate(edges):
            if u != node or v in visited:
                continue
            departures = [t] + [s for s in grid.times.tolist() if s > t]
            for depart in departures:
                walk(v, depart + naive_cost(success, duration, grid, e, depart), visited | {v})

    walk(source, t0, {source})
    return best


@st.composite
def random_instances(draw):
    n = draw(st.integers(2, 5))
    pairs = [(u, v) for u in range(n) for v in range(n) if u != v]
    edges = [pair for pair in pairs if draw(st.booleans())] or [pairs[0]]
    bins = draw(st.integers(1, 5))
    step = draw(st.sampled_from([1.0, 2.5, 10.0]))
    duration = draw(
        st.lists(
            st.lists(st.floats(0.0, 30.0), min_size=bins, max_size=bins),
            min_size=len(edges),
            max_size=len(edges),
        )
    )
    success = draw(
        st.lists(
            st.lists(st.sampled_from([0.0, 0.3, 0.5, 0.9, 1.0]), min_size=bins, max_size=bins),
            min_size=len(edges),
            max_size=len(edges),
        )
    )
    t0 = draw(st.floats(-5.0, bins * step + 5.0))
    source, goal = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
    return n, edges, success, duration, TimeGrid(0.0, step, bins), source, goal, t0


def graph_of(n: int, edges) -> nx.DiGraph:
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    graph.add_edges_from(edges)
    return graph


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_instances())
def test_equals_brute_force_over_routes_and_waits(instance):
    n, edges, success, duration, grid, source, goal, t0 = instance
    graph = graph_of(n, edges)
    assert list(graph.edges) == edges  # so the forecast rows are the edges' order
    forecast = Forecast(grid, np.array(success), np.array(duration), None, "random")
    planner = TimeDependentPlanner(graph, forecast)
    expected = brute_force_arrival(edges, success, duration, grid, source, goal, t0)
    if math.isinf(expected):
        with pytest.raises(ValueError, match="not reachable"):
            planner.plan(source, goal, t0)
        return
    route = planner.plan(source, goal, t0)
    assert route.arrival == pytest.approx(expected, rel=1e-12, abs=1e-9)
    assert planner.arrival_times(source, t0)[goal] == pytest.approx(expected, rel=1e-12, abs=1e-9)
    # The route is a real plan: legs chain, waits are non-negative, each leg's arrival is its
    # departure plus the edge's cost at that departure.
    ready = t0
    node = source
    for leg in route.legs:
        assert leg.source == node and edges[leg.edge] == (leg.source, leg.target)
        assert leg.depart >= ready
        cost = naive_cost(success, duration, grid, leg.edge, leg.depart)
        assert leg.arrive == pytest.approx(leg.depart + cost, rel=1e-12, abs=1e-9)
        ready, node = leg.arrive, leg.target
    assert node == goal


def time_expanded_arrival(edges, cost_of, n, source, goal, t0: int, horizon: int) -> float:
    """Dijkstra over the explicit graph of (node, integer time) states with unit waits."""
    expanded = nx.DiGraph()
    for t in range(t0, horizon):
        for v in range(n):
            expanded.add_edge((v, t), (v, t + 1), weight=1)
        for e, (u, v) in enumerate(edges):
            c = cost_of(e, t)
            if t + c <= horizon:
                expanded.add_edge((u, t), (v, t + c), weight=c)
    if (source, t0) not in expanded:
        return math.inf
    lengths = nx.single_source_dijkstra_path_length(expanded, (source, t0))
    reached = [t0 + d for (v, _), d in lengths.items() if v == goal]
    return min(reached, default=math.inf)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 4).flatmap(
        lambda n: st.tuples(
            st.just(n),
            st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), min_size=1),
            st.integers(1, 4),
            st.integers(0, 2**31 - 1),
            st.integers(0, 12),
        )
    )
)
def test_equals_an_explicit_time_expanded_search(params):
    n, pairs, bins, seed, t0 = params
    edges = sorted({(u, v) for u, v in pairs if u != v})
    if not edges:
        return
    rng = np.random.default_rng(seed)
    step = 4
    # integer durations and success in {1, 1/2, 1/4} so that every cost d / p is an integer
    duration = 4 * rng.integers(1, 6, (len(edges), bins))
    success = rng.choice([1.0, 0.5, 0.25], (len(edges), bins))
    grid = TimeGrid(0.0, float(step), bins)

    def cost_of(e, t):
        return int(duration[e, min(t // step, bins - 1)] / success[e, min(t // step, bins - 1)])

    planner = TimeDependentPlanner(graph_of(n, edges), Forecast(grid, success, duration, None, "x"))
    horizon = t0 + bins * step + n * int((duration / success).max()) + 1
    for goal in range(n):
        expected = time_expanded_arrival(edges, cost_of, n, 0, goal, t0, horizon)
        got = planner.arrival_times(0, float(t0))[goal]
        assert got == expected


# --- constant forecasts -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_constant_forecast_equals_networkx_dijkstra(seed):
    rng = np.random.default_rng(seed)
    graph = nx.gnp_random_graph(40, 0.1, seed=seed, directed=True)
    m = graph.number_of_edges()
    duration = rng.uniform(1.0, 20.0, m)
    success = rng.uniform(0.2, 1.0, m)
    for (u, v), d, p in zip(graph.edges, duration, success, strict=True):
        graph.edges[u, v]["weight"] = d / p
    bins = 6  # constant over bins, so no wait ever helps
    forecast = forecast_of(
        np.repeat(success[:, None], bins, 1), np.repeat(duration[:, None], bins, 1), step=50.0
    )
    planner = TimeDependentPlanner(graph, forecast)
    t0 = 123.0
    for source in range(0, 40, 7):
        reference = nx.single_source_dijkstra_path_length(graph, source)
        arrival = planner.arrival_times(source, t0)
        for node in range(40):
            if node in reference:
                assert arrival[node] - t0 == pytest.approx(reference[node], rel=1e-12)
            else:
                assert np.isinf(arrival[node])
        goal = max(reference, key=reference.get)
        route = planner.plan(source, goal, t0)
        weight = sum(graph.edges[leg.source, leg.target]["weight"] for leg in route.legs)
        assert weight == pytest.approx(reference[goal], rel=1e-12)
        assert all(w == 0 for w in route.waits)


# --- retiming and risk --------------------------------------------------------------------------


def test_retime_follows_the_planned_departures_on_other_costs():
    duration = [[5, 5, 5], [30, 30, 30], [30, 30, 1]]
    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 3)), duration))
    route = planner.plan("a", "c", 0.0)  # a -> b at 0, wait, b -> c at 20
    slower = TimeDependentPlanner(
        triangle(), forecast_of(np.ones((3, 3)), [[25, 25, 25], [30, 30, 30], [30, 30, 1]])
    )
    retimed = slower.retime(route)
    # b reached at 25 (after the planned 20): leaves at once, bin 2 costs 1 s.
    assert [leg.depart for leg in retimed.legs] == pytest.approx([0.0, 25.0])
    assert retimed.arrival == pytest.approx(26.0)


def test_risk_averse_cost_prefers_the_reliable_route():
    # a->c direct: 10 s, success 0.5 (mean 20, 0.95-quantile 10 * 5 = 50 s);
    # a->b->c: 12.5 + 12.5 s, always succeeds (25 s at any level).
    success = [[1.0], [0.5], [1.0]]
    duration = [[12.5], [10.0], [12.5]]
    forecast = forecast_of(success, duration)
    mean = TimeDependentPlanner(triangle(), forecast).plan("a", "c", 0.0)
    assert mean.nodes == [0, 2] and mean.duration == pytest.approx(20.0)
    quantile = TimeDependentPlanner(triangle(), forecast, RetryCost("quantile", 0.95))
    assert quantile.plan("a", "c", 0.0).nodes == [0, 1, 2]
    assert quantile.plan("a", "b", 0.0).duration == pytest.approx(12.5)
    # CVaR 0.5 of 10 N, N ~ Geometric(1/2): mean of the worst half = 10 (1 + 0.5 / 0.25) = 30
    cvar = TimeDependentPlanner(triangle(), forecast, RetryCost("cvar", 0.5))
    assert cvar.plan("a", "c", 0.0).nodes == [0, 1, 2]
    assert cvar.travel_time("a", "c", 0.0) == pytest.approx(25.0)


# --- the compiled-graph structure the kernels take --------------------------------------------


def test_the_kernels_refuse_a_structure_that_is_not_a_compiled_graph():
    from numba.core.errors import TypingError

    from chronoenv.envs.goal_times import GoalPlan
    from planners.td_dijkstra import earliest_route, route_of_values

    duration = [[5, 5, 5], [30, 30, 30], [30, 30, 1]]
    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 3)), duration))
    graph = planner.compiled
    assert earliest_route(graph, 0, 0.0, 2) is not None  # the right structure routes
    wrong = {
        "a GoalPlan": (earliest_route, GoalPlan(graph, 10.0)),
        "the plain tuple": (earliest_route, tuple(graph)),
        "a GoalPlan's values": (route_of_values, GoalPlan(graph, 10.0).values()),
        "a tuple one field short": (route_of_values, tuple(graph)[1:]),
    }
    for name, (kernel, structure) in wrong.items():
        with pytest.raises((TypingError, TypeError)):  # a compile-time error, never a route
            kernel(structure, 0, 0.0, 2)
            pytest.fail(f"{name} routed")


def test_a_compiled_graph_refuses_tables_of_another_map():
    from planners.td_dijkstra import CompiledGraph

    duration = [[5, 5, 5], [30, 30, 30], [30, 30, 1]]
    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 3)), duration))
    square = nx.DiGraph([("a", "b"), ("b", "c"), ("c", "d"), ("d", "a")])
    with pytest.raises(ValueError, match="do not fit a map of 4 edge slots"):
        CompiledGraph.of(GraphArrays.from_graph(square), planner.tables)


def test_the_compiled_graph_shares_the_tables_a_belief_reprices():
    duration = [[5, 5, 5], [30, 30, 30], [30, 30, 1]]
    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 3)), duration))
    assert planner.compiled.cost is planner.tables.cost
    assert planner.compiled.best_later is planner.tables.best_later
    assert planner.compiled.indptr is planner.arrays.indptr


# --- a whole trip on a realised truth (walk_trip_on) -------------------------------------------


def naive_trip(planner, truth, filled, cell_of, node, now, goal, end, tries):
    """The trip as a Python loop over `plan(...).first_leg()`: (node, time, attempts, chunks
    drawn in order); a chunk is drawn (marked filled) when an attempt first needs it."""
    attempts, drawn = [], []
    for _ in range(tries):
        if node == goal or not now < end:
            break
        leg = planner.plan(node, goal, now).first_leg()
        if leg.depart > now:
            now = min(leg.depart, end)
            continue
        cell = cell_of(now)
        if not filled[cell // CHUNK]:
            filled[cell // CHUNK] = True
            drawn.append(cell // CHUNK)
        arrive = now + float(truth.duration[cell, leg.edge])
        success = bool(truth.success[cell, leg.edge])
        attempts.append((leg.edge, now, arrive - now, success))
        now = arrive
        if success:
            node = leg.target
    return node, now, attempts, drawn


def compiled_trip(planner, truth, node, now, goal, end, tries):
    """`walk_trip_on` called until it ends, drawing the chunks it asks for."""
    from planners.td_dijkstra import TRIP_NEEDS_CHUNK, TripLog, search_scratch, walk_trip_on

    log = TripLog(*(np.empty(tries, dtype) for dtype in (np.int64, float, float, bool)))
    scratch = search_scratch(planner.compiled)
    attempts, drawn, status, logged = [], [], TRIP_NEEDS_CHUNK, 0
    while status == TRIP_NEEDS_CHUNK:
        status, node, now, tries, logged, chunk = walk_trip_on(
            planner.compiled, truth, log, scratch, node, now, goal, end, tries, logged
        )
        if status == TRIP_NEEDS_CHUNK:
            truth.filled[chunk] = True
            drawn.append(chunk)
    attempts = list(zip(*(column[:logged].tolist() for column in log), strict=True))
    return status, node, now, attempts, drawn


CHUNK = 4  # cells per chunk of the test truths


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_instances(), st.integers(0, 2**32 - 1), st.integers(1, 40))
def test_walk_trip_equals_a_loop_over_planned_first_legs(instance, seed, tries):
    from planners.td_dijkstra import TRIP_ENDED, TripTruth

    n, edges, success, duration, grid, source, goal, t0 = instance
    planner = TimeDependentPlanner(
        graph_of(n, edges), forecast_of(success, duration, step=grid.step)
    )
    if not np.isfinite(planner.arrival_times(source, t0)[goal]):
        return  # unreachable goals: see the test below
    rng = np.random.default_rng(seed)
    origin, cell_step, n_cells = -10.0, 1.5, 40
    t0 = max(t0, origin)
    # Durations on a coarse lattice, so ties between attempts and bin starts happen.
    truth_duration = rng.integers(0, 12, (n_cells, len(edges))) * 0.75
    truth = TripTruth(
        rng.random((n_cells, len(edges))) < 0.6,
        truth_duration,
        rng.random(-(-n_cells // CHUNK)) < 0.5,
        origin,
        cell_step,
        CHUNK,
    )
    filled = truth.filled.copy()
    end = t0 + rng.uniform(0.0, 60.0)

    def cell_of(t):
        return min(int((t - origin) // cell_step), n_cells - 1)

    expected = naive_trip(planner, truth, filled, cell_of, source, t0, goal, end, tries)
    status, *got = compiled_trip(planner, truth, source, t0, goal, end, tries)
    assert status == TRIP_ENDED
    assert got == list(expected)
    assert (truth.filled == filled).all()


def test_walk_trip_reports_an_unreachable_goal():
    from planners.td_dijkstra import TRIP_UNREACHABLE, TripTruth

    planner = TimeDependentPlanner(triangle(), forecast_of(np.ones((3, 1)), np.ones((3, 1))))
    truth = TripTruth(np.ones((4, 3), bool), np.ones((4, 3)), np.ones(1, bool), 0.0, 1.0, CHUNK)
    status, node, now, *_ = compiled_trip(planner, truth, 2, 0.5, 0, 10.0, 5)
    assert (status, node, now) == (TRIP_UNREACHABLE, 2, 0.5)
