"""The time-dependent planner against networkx's static Dijkstra, the scheduler, and what
planning on a forecast is worth on the recorded Witham Wharf map."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import networkx as nx
import numpy as np

from benchmarks._timing import best_time
from chronoenv.core.forecast import Forecast, build_forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data import data_root
from chronoenv.utils.markdown import markdown_table
from planners import (
    TimeDependentPlanner,
    TimedTask,
    exact_schedule,
    heuristic_schedule,
    oracle_planner,
    static_planner,
)
from predictors import FreMEn

WEEK_BINS = 2016  # a week of 5-minute bins
QUERIES = 200


def grid_map(rows: int, cols: int, seed: int = 0) -> tuple[nx.DiGraph, Forecast]:
    """A rows x cols grid (both directions) with daily-varying durations and success."""
    rng = np.random.default_rng(seed)
    graph = nx.DiGraph(nx.convert_node_labels_to_integers(nx.grid_2d_graph(rows, cols)))
    m = graph.number_of_edges()
    day = 2 * np.pi * np.arange(WEEK_BINS) / 288
    base = rng.uniform(10.0, 30.0, (m, 1))
    phase = rng.uniform(0, 2 * np.pi, (m, 1))
    duration = base * (1.2 + 0.8 * np.sin(day[None, :] + phase))
    success = np.clip(0.9 + 0.2 * np.cos(day[None, :] + 2 * phase), 0.0, 1.0)
    forecast = Forecast(TimeGrid(0.0, 300.0, WEEK_BINS), success, duration, None, "synthetic")
    return graph, forecast


def with_static_weights(graph: nx.DiGraph, planner: TimeDependentPlanner) -> nx.DiGraph:
    """The same graph weighted by each edge's mean cost over the bins (networkx's input)."""
    mean_cost = planner.tables.cost.mean(axis=0)[np.argsort(planner.arrays.edge_of_slot)]
    weighted = nx.DiGraph()
    weighted.add_nodes_from(range(graph.number_of_nodes()))
    for e, (u, v) in enumerate(graph.edges):
        weighted.add_edge(
            planner.arrays.node_index[u], planner.arrays.node_index[v], weight=mean_cost[e]
        )
    return weighted


def query_rows(name: str, graph: nx.DiGraph, forecast: Forecast) -> list[list[object]]:
    planner = TimeDependentPlanner(graph, forecast)  # compiles (or loads) the kernels first
    build = best_time(lambda: TimeDependentPlanner(graph, forecast), repeat=1)
    weighted = with_static_weights(graph, planner)
    rng = np.random.default_rng(1)
    n = planner.arrays.n_nodes
    grid = forecast.grid
    queries = [
        (int(rng.integers(n)), int(rng.integers(n)), float(rng.uniform(grid.start, grid.end)))
        for _ in range(QUERIES)
    ]
    planner.plan(0, 1, 0.0)  # compiled before timing

    searches = {
        "td_all": lambda s, g, t: planner.arrival_times(s, t),
        "td_route": lambda s, g, t: planner.plan(s, g, t),
        "nx_all": lambda s, g, t: nx.single_source_dijkstra(weighted, s),
        "nx_route": lambda s, g, t: nx.dijkstra_path(weighted, s, g),
    }
    times = {
        name: best_time(lambda search=search: [search(*q) for q in queries]) / QUERIES
        for name, search in searches.items()
    }
    return [
        [
            name,
            f"{n} / {planner.arrays.n_edges} / {grid.count}",
            f"{build * 1e3:.0f}",
            f"{times['td_all'] * 1e6:.1f}",
            f"{times['nx_all'] * 1e6:.1f}",
            f"{times['nx_all'] / times['td_all']:.1f}x",
            f"{times['td_route'] * 1e6:.1f}",
            f"{times['nx_route'] * 1e6:.1f}",
            f"{times['nx_route'] / times['td_route']:.1f}x",
        ]
    ]


QUERY_HEADER = [
    "map",
    "nodes / edges / bins",
    "build (ms)",
    "TD all nodes (us)",
    "nx single_source_dijkstra (us)",
    "speed-up",
    "TD route (us)",
    "nx dijkstra_path (us)",
    "speed-up",
]


def witham_setup(data: Path):
    from chronoenv.data.recorded_worlds import witham_world

    world = witham_world(root=data)
    week = TimeGrid(world.split_time, 300.0, WEEK_BINS)
    return world, build_forecast(world, FreMEn(2), week)


def witham_quality(world, forecast) -> str:
    """Expected travel time on the truth (the oracle's tables) of each planner's routes."""
    oracle = oracle_planner(world)
    planners = {
        "static (learn means)": static_planner(world),
        "FreMEn_2, 5-min bins": TimeDependentPlanner(world, forecast),
        "oracle": oracle,
    }
    rng = np.random.default_rng(2)
    n = len(world.nodes)
    start, end = world.act_span
    pairs = [tuple(int(x) for x in rng.choice(n, 2, replace=False)) for _ in range(300)]
    starts = rng.uniform(start, min(end, start + 7 * 86400) - 3600, len(pairs))
    rows = []
    best = np.array(
        [oracle.plan(s, g, float(t)).duration for (s, g), t in zip(pairs, starts, strict=True)]
    )
    for name, planner in planners.items():
        on_truth = np.array(
            [
                oracle.retime(planner.plan(s, g, float(t))).duration
                for (s, g), t in zip(pairs, starts, strict=True)
            ]
        )
        rows.append(
            [
                name,
                f"{on_truth.mean():.1f}",
                f"{np.median(on_truth):.1f}",
                f"{(on_truth / best).mean():.3f}",
                f"{np.median(on_truth / best):.3f}",
                f"{(on_truth > best + 1e-6).mean():.0%}",
            ]
        )
    table = markdown_table(
        [
            "planner",
            "mean (s)",
            "median (s)",
            "mean ratio to oracle",
            "median ratio",
            "queries worse than oracle",
        ],
        rows,
    )
    return (
        f"{len(pairs)} random (start, goal, time) queries over the first act week; each "
        "planner's route followed on the truth (expected time with retries, the oracle's "
        "1-minute tables). The replayed truth of an edge near a recorded failure has success "
        "0, priced 100 x its duration (success floor 0.01): such edges make the mean.\n\n" + table
    )


def schedule_table() -> str:
    from chronoenv.data.synthetic import synthetic_world

    world = synthetic_world()
    planner = oracle_planner(world)
    rng = np.random.default_rng(3)
    t0 = world.split_time + 8 * 3600

    def tasks(count: int) -> list[TimedTask]:
        out = []
        for _ in range(count):
            opens = t0 + rng.uniform(0, 8 * 3600)
            out.append(
                TimedTask(
                    world.nodes[int(rng.integers(len(world.nodes)))],
                    opens,
                    opens + rng.uniform(900, 4 * 3600),
                    rng.uniform(300, 1800),
                    float(rng.integers(1, 4)),
                )
            )
        return out

    exact_schedule(planner, tasks(3), "Corridor0", t0)  # compiled before timing
    heuristic_schedule(planner, tasks(3), "Corridor0", t0)
    rows = []
    for count in (6, 8, 10, 12):
        instance = tasks(count)
        exact = exact_schedule(planner, instance, "Corridor0", t0)
        heuristic = heuristic_schedule(planner, instance, "Corridor0", t0)
        exact_time = best_time(partial(exact_schedule, planner, instance, "Corridor0", t0))
        heuristic_time = best_time(partial(heuristic_schedule, planner, instance, "Corridor0", t0))
        rows.append(
            [
                count,
                f"{exact_time * 1e3:.1f}",
                f"{heuristic_time * 1e3:.1f}",
                f"{exact.priority:g} / {heuristic.priority:g}",
                f"{len(exact.order)} / {len(heuristic.order)}",
            ]
        )
    for count in (30, 60):
        instance = tasks(count)
        heuristic_time = best_time(
            partial(heuristic_schedule, planner, instance, "Corridor0", t0), repeat=1
        )
        heuristic = heuristic_schedule(planner, instance, "Corridor0", t0)
        rows.append(
            [
                count,
                "-",
                f"{heuristic_time * 1e3:.1f}",
                f"- / {heuristic.priority:g}",
                f"- / {len(heuristic.order)}",
            ]
        )
    table = markdown_table(
        ["tasks", "exact DP (ms)", "heuristic (ms)", "priority exact / heuristic", "tasks done"],
        rows,
    )
    return (
        "Random tasks (windows 15 min-4 h, 5-30 min, priority 1-3) over a working day on the "
        f"synthetic office ({len(world.nodes)} nodes), travel from the oracle planner.\n\n" + table
    )


def run() -> str:
    rows = []
    for name, (r, c) in (("grid 5x10", (5, 10)), ("grid 25x40", (25, 40))):
        rows += query_rows(name, *grid_map(r, c))
    data = data_root()
    witham = None
    if (data / "witham_wharf_edges").is_dir():
        witham = witham_setup(data)
        rows += query_rows("Witham Wharf (FreMEn_2)", witham[0].graph, witham[1])
    sections = [
        "## Time-dependent planner against networkx\n\n"
        f"Time per query, mean over {QUERIES} random (start, goal, time) queries; networkx runs "
        "its static Dijkstra on the same graph weighted by each edge's mean cost. TD all "
        "nodes: earliest arrival at every node (like single_source_dijkstra); TD route: "
        "the route to one goal with its legs and waits (like dijkstra_path). Build: CSR "
        "arrays, cost and suffix-minimum tables.\n\n" + markdown_table(QUERY_HEADER, rows)
    ]
    if witham is not None:
        sections.append("## Planning on a forecast, Witham Wharf\n\n" + witham_quality(*witham))
    else:
        sections.append(f"## Planning on a forecast, Witham Wharf\n\nskipped: no data at {data}")
    sections.append("## Day scheduler\n\n" + schedule_table())
    return "\n\n".join(sections)
