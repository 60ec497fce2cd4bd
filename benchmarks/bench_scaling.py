"""How the route query, the env step and `compare` grow with the map and the log.

1. The time-dependent route query (`planners.TimeDependentPlanner`) against scipy's static
   single-source `scipy.sparse.csgraph.dijkstra` on the same office-like maps of 100 to
   100,000 nodes, timed alternately in one run; the growth exponent of each is the slope of
   log time against log nodes (least squares).
2. TopoNav-v0 steps (through `gym.make`, valid random actions) and a small `compare` (the
   nav task, Hist and the static and oracle rows, one seed) against map size and learn-log
   length, each point in its own interpreter so that its peak resident memory is its own.

`python -m benchmarks.run --only bench_scaling --out DIR/scaling.md` writes the tables and
DIR/scaling.png (the log-log curves); `print_point(kind, nodes, weeks)` prints one point's
measures as JSON.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra, minimum_spanning_tree

from benchmarks._timing import best_time
from benchmarks.bench_envs import interleaved_rounds
from chronoenv.core.forecast import Forecast
from chronoenv.core.processes import GriddedTraversal
from chronoenv.core.timegrid import DAY, MONDAY_ORIGIN, WEEK, TimeGrid
from chronoenv.core.world import NOMINAL_SPEED, World
from chronoenv.data.synthetic import DURATION_NOISE, FAILURE_TIMEOUT, _attempts
from chronoenv.utils.atomic import atomic_path
from chronoenv.utils.markdown import markdown_table
from planners import TimeDependentPlanner
from planners.edge_costs import RetryCost

ROUTE_SIZES = (100, 1_000, 10_000, 100_000)
# Queries per timed run and runs per size: fewer where one query takes long.
ROUTE_QUERIES = {100: 400, 1_000: 200, 10_000: 40, 100_000: 8}
ROUTE_REPEATS = {100: 5, 1_000: 5, 10_000: 3, 100_000: 3}
MAP_SIZES = (20, 200, 2_000)
LOG_WEEKS = (1, 10, 52)
MAP_SWEEP_WEEKS = 1  # the learn log of the map-size points
LOG_SWEEP_NODES = 20  # the map of the log-length points
ACT_WEEKS = 1
STEP = 900.0  # seconds per bin of the worlds' tables and of the route forecasts
FORECAST_BINS = 96  # a day of STEP bins: the route benchmark's forecast
SPACING = 6.0  # metres between neighbouring corridor junctions
EXTRA_EDGE_SHARE = 0.6  # grid edges kept beyond a spanning tree: mean degree about 3.2
ATTEMPT_INTERVAL = 3600.0  # mean seconds between logged attempts of one edge
ENV_STEPS = 20_000  # per run, and at most ENV_NODE_STEPS / nodes: a step grows with the map
ENV_NODE_STEPS = 4_000_000
ENV_REPEATS = 3
COMPARE_EPISODES = 5
POINT_TIMEOUT = 600.0
TOPO_NAV = "chronoenv/TopoNav-v0"
WORLD_NAME = "scaling"


def office_graph(n_nodes: int, seed: int = 0) -> nx.DiGraph:
    """A planar office-like map of `n_nodes` corridor junctions (integers 0..n-1): the first
    n cells of a near-square grid, SPACING metres apart, joined by a random spanning tree of
    the grid plus EXTRA_EDGE_SHARE of its other edges; every corridor goes both ways."""
    if not isinstance(n_nodes, int) or n_nodes < 2:
        raise ValueError(f"n_nodes must be an integer >= 2, got {n_nodes!r}")
    rng = np.random.default_rng(seed)
    cols = math.ceil(math.sqrt(n_nodes))
    index = np.arange(n_nodes)
    right = index[(index % cols < cols - 1) & (index + 1 < n_nodes)]
    down = index[index + cols < n_nodes]
    ends = np.concatenate(
        [np.column_stack([right, right + 1]), np.column_stack([down, down + cols])]
    )
    weights = rng.uniform(1.0, 2.0, len(ends))
    tree = minimum_spanning_tree(
        csr_array((weights, (ends[:, 0], ends[:, 1])), shape=(n_nodes, n_nodes))
    )
    in_tree = np.asarray(tree[ends[:, 0], ends[:, 1]]).ravel() > 0
    kept = ends[in_tree | (rng.random(len(ends)) < EXTRA_EDGE_SHARE)]
    jitter = rng.uniform(-0.2, 0.2, (n_nodes, 2)) * SPACING
    pos = np.column_stack([index % cols, index // cols]) * SPACING + jitter
    graph = nx.DiGraph()
    graph.add_nodes_from((i, {"pos": (float(x), float(y))}) for i, (x, y) in enumerate(pos))
    lengths = np.linalg.norm(pos[kept[:, 0]] - pos[kept[:, 1]], axis=1)
    for (u, v), length in zip(kept.tolist(), lengths.tolist(), strict=True):
        graph.add_edge(u, v, length=length)
        graph.add_edge(v, u, length=length)
    return graph


def daily_tables(
    graph: nx.DiGraph, times: np.ndarray, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(success probability, mean duration) per edge (graph order) and time: each edge's
    nominal duration slowed by up to 2x and its success dipping to 0.7 on a daily rhythm of
    its own phase."""
    rng = np.random.default_rng(seed)
    lengths = np.array([length for _, _, length in graph.edges(data="length")])
    phase = rng.uniform(0, 2 * np.pi, (len(lengths), 1))
    day = 2 * np.pi * np.mod(times - MONDAY_ORIGIN, DAY)[None, :] / DAY
    duration = (lengths / NOMINAL_SPEED)[:, None] * (1.5 + 0.5 * np.sin(day + phase))
    success = np.clip(0.9 + 0.2 * np.cos(day + 2 * phase), 0.0, 1.0)
    return success, duration


def daily_forecast(graph: nx.DiGraph) -> Forecast:
    """The tables of `daily_tables` over one day of FORECAST_BINS bins."""
    grid = TimeGrid(MONDAY_ORIGIN, STEP, FORECAST_BINS)
    success, duration = daily_tables(graph, grid.times)
    return Forecast(grid, success, duration, None, "daily")


def scaling_world(nodes: int, learn_weeks: int, seed: int = 0) -> World:
    """An `office_graph` world whose truth is `daily_tables` on STEP bins, with `learn_weeks`
    of logged attempts (one per edge every ATTEMPT_INTERVAL seconds on average, drawn as the
    synthetic world draws them) then ACT_WEEKS to act in; no doors, no people."""
    graph = office_graph(nodes, seed)
    clock = TimeGrid(MONDAY_ORIGIN, STEP, (learn_weeks + ACT_WEEKS) * WEEK // int(STEP))
    success, duration = daily_tables(graph, clock.times, seed)
    attempts = _attempts(np.random.default_rng(seed), clock, success, duration, ATTEMPT_INTERVAL)
    traversal = GriddedTraversal(
        clock, success, duration, attempts, DURATION_NOISE, FAILURE_TIMEOUT
    )
    return World(
        graph,
        span=(clock.start, clock.end),
        split_time=clock.start + learn_weeks * WEEK,
        traversal=traversal,
        name=f"scaling(nodes={nodes}, learn_weeks={learn_weeks}, seed={seed})",
        resolution=STEP,
    )


def static_csgraph(graph: nx.DiGraph, forecast: Forecast) -> csr_array:
    """scipy's input: the map weighted by each edge's mean retry cost over the bins."""
    weights = RetryCost()(forecast.success, forecast.duration).mean(axis=1)
    ends = np.array(graph.edges, dtype=np.int64)
    n = graph.number_of_nodes()
    return csr_array((weights, (ends[:, 0], ends[:, 1])), shape=(n, n))


def route_point(nodes: int, seed: int = 0) -> dict[str, Any]:
    """Seconds per query, one value per interleaved round, of the TD search (to every node,
    and the route to one goal) and of scipy's static single-source Dijkstra (distances and
    predecessors) on one map."""
    graph = office_graph(nodes, seed)
    forecast = daily_forecast(graph)
    planner = TimeDependentPlanner(graph, forecast)
    csgraph = static_csgraph(graph, forecast)
    rng = np.random.default_rng(seed + 1)
    count = ROUTE_QUERIES[nodes]
    sources, goals = rng.integers(nodes, size=(2, count)).tolist()
    starts = rng.uniform(forecast.grid.start, forecast.grid.end, count).tolist()
    planner.plan(0, 1, starts[0])  # compiled before timing
    dijkstra(csgraph, indices=0, return_predecessors=True)

    def td_all() -> None:
        for s, t in zip(sources, starts, strict=True):
            planner.arrival_times(s, t)

    def td_route() -> None:
        for s, g, t in zip(sources, goals, starts, strict=True):
            planner.plan(s, g, t)

    def scipy_all() -> None:
        for s in sources:
            dijkstra(csgraph, indices=s, return_predecessors=True)

    runs = {"td_all": td_all, "td_route": td_route, "scipy": scipy_all}
    rounds = interleaved_rounds(
        {name: partial(best_time, run, 1) for name, run in runs.items()}, ROUTE_REPEATS[nodes]
    )
    per_query = {name: np.array(seconds) / count for name, seconds in rounds.items()}
    return {"nodes": nodes, "edges": graph.number_of_edges(), **per_query}


def growth_exponent(sizes: Sequence[float], seconds: Sequence[float]) -> float:
    """The least-squares slope of log seconds against log size."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def peak_memory_mb() -> float:
    """This process's peak resident set size in MB: VmHWM of /proc/self/status, which
    starts afresh in a new program (ru_maxrss would keep the peak of the parent that forked
    it)."""
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("/proc/self/status has no VmHWM line: peak memory needs Linux")


def valid_action_rate(env, steps: int, rng: np.random.Generator) -> float:
    """Steps per second of `env` under uniformly drawn valid actions (those of
    `info["action_mask"]` where the env gives one), resets included."""
    uniforms = rng.random(steps).tolist()
    every = np.ones(env.action_space.n, dtype=bool)
    _, info = env.reset()
    step, reset, flatnonzero = env.step, env.reset, np.flatnonzero
    start = time.perf_counter()
    for u in uniforms:
        valid = flatnonzero(info.get("action_mask", every))
        _, _, terminated, truncated, info = step(int(valid[int(u * valid.size)]))
        if terminated or truncated:
            _, info = reset()
    return steps / (time.perf_counter() - start)


def env_point(nodes: int, weeks: int) -> dict[str, float]:
    """TopoNav (Hist forecast) and CartPole-v1 steps/s on one world, best of ENV_REPEATS
    interleaved runs after a first run of TopoNav; and the world's and env's build times."""
    import gymnasium as gym

    import chronoenv  # noqa: F401  (registers the ids)

    start = time.perf_counter()
    world = scaling_world(nodes, weeks)
    built = time.perf_counter()
    envs = {
        "topo_nav": gym.make(TOPO_NAV, config={"world": world, "predictor": "hist"}),
        "cartpole": gym.make("CartPole-v1"),
    }
    envs["topo_nav"].reset(seed=0)
    made = time.perf_counter()
    envs["cartpole"].reset(seed=0)
    rng = np.random.default_rng(0)
    steps = min(ENV_STEPS, ENV_NODE_STEPS // nodes)
    valid_action_rate(envs["topo_nav"], steps, rng)
    best = dict.fromkeys(envs, 0.0)
    for _ in range(ENV_REPEATS):
        for name, env in envs.items():
            best[name] = max(best[name], valid_action_rate(env, steps, rng))
    return {
        "world_s": built - start,
        "env_s": made - built,
        "steps_per_s": best["topo_nav"],
        "cartpole_steps_per_s": best["cartpole"],
    }


def compare_point(nodes: int, weeks: int) -> dict[str, float]:
    """Seconds of a small `compare` (nav task; static, Hist and oracle rows; one seed of
    COMPARE_EPISODES episodes; in this process) on one world, and of building the world.

    The world is registered under WORLD_NAME in this process only, which is why the
    comparison runs with n_jobs=1: worker processes would not see it.
    """
    from chronoenv.app.compare.comparison import Comparison, run_comparison
    from chronoenv.app.compare.forecasts import world_of
    from chronoenv.app.compare.specs import WorldSpec
    from chronoenv.data.worlds import WORLDS, WorldBuilder

    WORLDS[WORLD_NAME] = WorldBuilder(scaling_world, recorded=False)
    with tempfile.TemporaryDirectory(prefix="bench_scaling_") as scratch:
        spec = WorldSpec(WORLD_NAME, {"nodes": nodes, "learn_weeks": weeks}, scratch)
        start = time.perf_counter()
        world_of(spec)
        built = time.perf_counter()
        comparison = Comparison(
            world=spec,
            tasks=("nav",),
            models=({"name": "hist"},),
            seeds=1,
            episodes=COMPARE_EPISODES,
        )
        result = run_comparison(
            comparison,
            Path(scratch) / "out",
            n_jobs=1,
            progress=False,
            render=False,
            log=lambda _: None,
        )
        done = time.perf_counter()
    if result.sweep.errors:
        raise RuntimeError(f"compare on {spec} failed: {result.sweep.errors[0].get('error')}")
    return {"world_s": built - start, "compare_s": done - built}


POINTS: dict[str, Callable[[int, int], dict[str, float]]] = {
    "env": env_point,
    "compare": compare_point,
}


def measured_point(kind: str, nodes: int, weeks: int) -> dict[str, Any]:
    """`POINTS[kind](nodes, weeks)` run in a fresh interpreter (forecast cache off), with that
    interpreter's peak memory."""
    environment = {**os.environ, "CHRONOENV_CACHE": "off"}
    call = f"print_point({kind!r}, {nodes:d}, {weeks:d})"
    command = [sys.executable, "-c", f"from benchmarks.bench_scaling import print_point; {call}"]
    done = subprocess.run(
        command,
        capture_output=True,
        text=True,
        env=environment,
        cwd=Path(__file__).resolve().parents[1],  # where `benchmarks` imports from
        timeout=POINT_TIMEOUT,
    )
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-2000:]}")
    return {"nodes": nodes, "weeks": weeks, **json.loads(done.stdout.splitlines()[-1])}


def sweep_points() -> list[tuple[int, int]]:
    """(nodes, learn weeks) of every env and compare point: the map sizes at
    MAP_SWEEP_WEEKS, then the log lengths on LOG_SWEEP_NODES (their shared point once)."""
    points = [(nodes, MAP_SWEEP_WEEKS) for nodes in MAP_SIZES]
    points += [(LOG_SWEEP_NODES, weeks) for weeks in LOG_WEEKS]
    return list(dict.fromkeys(points))


ROUTE_RUNS = {"td_all": "TD all nodes", "td_route": "TD route", "scipy": "scipy"}


def ratio_range(scipy: np.ndarray, ours: np.ndarray) -> str:
    """scipy's time over ours within each round: the median [min-max] over rounds."""
    ratios = scipy / ours
    return f"{np.median(ratios):.2f}x [{ratios.min():.2f}-{ratios.max():.2f}]"


def exponents(rows: list[dict[str, Any]]) -> str:
    """Each run's growth exponent (of its best times) over every size and over 1,000 up."""
    parts = []
    for key, label in ROUTE_RUNS.items():
        every = growth_exponent([r["nodes"] for r in rows], [r[key].min() for r in rows])
        large = [r for r in rows if r["nodes"] >= 1_000]
        from_1k = growth_exponent([r["nodes"] for r in large], [r[key].min() for r in large])
        parts.append(f"{label} {every:.2f} ({from_1k:.2f} from 1,000 nodes)")
    return ", ".join(parts)


def route_section(rows: list[dict[str, Any]]) -> str:
    table = markdown_table(
        [
            "nodes / edges",
            *(f"{label} (us)" for label in ROUTE_RUNS.values()),
            "scipy / TD all",
            "scipy / TD route",
        ],
        [
            [
                f"{r['nodes']:,} / {r['edges']:,}",
                *(f"{r[key].min() * 1e6:,.1f}" for key in ROUTE_RUNS),
                ratio_range(r["scipy"], r["td_all"]),
                ratio_range(r["scipy"], r["td_route"]),
            ]
            for r in rows
        ],
    )
    return (
        "## Route query against scipy, by map size\n\n"
        f"Office-like maps (`office_graph`: a grid's spanning tree plus {EXTRA_EDGE_SHARE:.0%} "
        f"of its other edges, both ways), a forecast of {FORECAST_BINS} bins of {STEP:g} s "
        "(daily rhythms per edge); time per query over random (source, goal, start time), "
        "best of 3-5 interleaved rounds; ratios within a round, median [range] over rounds. "
        "TD all nodes: `arrival_times` (earliest arrival at every node, with waiting); TD "
        "route: `plan` to one goal (its search stops there, legs included); scipy: "
        "`scipy.sparse.csgraph.dijkstra(indices=source, return_predecessors=True)` on each "
        "edge's mean retry cost: static, to every node.\n\n"
        f"{table}\n\nGrowth exponents (slope of log time against log nodes): "
        f"{exponents(rows)}."
    )


def sweep_section(env: list[dict], compare: list[dict]) -> str:
    compare_at = {(c["nodes"], c["weeks"]): c for c in compare}
    rows = []
    for e in env:
        c = compare_at[e["nodes"], e["weeks"]]
        rows.append(
            [
                f"{e['nodes']:,}",
                str(e["weeks"]),
                f"{e['world_s']:.2f}",
                f"{e['env_s']:.2f}",
                f"{e['steps_per_s']:,.0f}",
                f"{e['steps_per_s'] / e['cartpole_steps_per_s']:.2f}",
                f"{e['peak_mb']:,.0f}",
                f"{c['compare_s']:.1f}",
                f"{c['peak_mb']:,.0f}",
            ]
        )
    table = markdown_table(
        [
            "nodes",
            "learn weeks",
            "world build (s)",
            "gym.make + reset (s)",
            "TopoNav steps/s",
            "vs CartPole",
            "env peak MB",
            "compare nav (s)",
            "compare peak MB",
        ],
        rows,
    )
    return (
        "## Env step and `compare` by map size and log length\n\n"
        f"`scaling_world`: an office-like map, truth on {STEP:g} s bins, one logged attempt "
        f"per edge every {ATTEMPT_INTERVAL:g} s on average over the learn weeks, then "
        f"{ACT_WEEKS} act week. TopoNav-v0 through `gym.make` with a Hist forecast, valid "
        f"random actions, {ENV_STEPS:,} steps per run (at most {ENV_NODE_STEPS:,} / nodes), "
        f"best of {ENV_REPEATS} runs "
        "interleaved with CartPole-v1's in the same process. compare: the nav task, static, "
        f"Hist and oracle rows, 1 seed of {COMPARE_EPISODES} episodes, one process (world "
        "build excluded, fitting included). Each point runs in its own interpreter with "
        "the forecast cache off; peak MB is its peak resident set size.\n\n" + table
    )


def plot(route: list[dict], env: list[dict], compare: list[dict], path: Path) -> Path:
    """The log-log curves of the three sections, written atomically to `path` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    nodes = [r["nodes"] for r in route]
    for key, label in ROUTE_RUNS.items():
        axes[0].plot(nodes, [r[key].min() * 1e3 for r in route], "o-", label=label)
    axes[0].set(xlabel="nodes", ylabel="ms per query", title="route query")
    by_nodes = [e for e in env if e["weeks"] == MAP_SWEEP_WEEKS]
    by_weeks = [e for e in env if e["nodes"] == LOG_SWEEP_NODES]
    compare_at = {(c["nodes"], c["weeks"]): c for c in compare}
    for ax, points, key, xlabel in (
        (axes[1], by_nodes, "nodes", f"nodes ({MAP_SWEEP_WEEKS} learn week)"),
        (axes[2], by_weeks, "weeks", f"learn weeks ({LOG_SWEEP_NODES} nodes)"),
    ):
        xs = [p[key] for p in points]
        matched = [compare_at[p["nodes"], p["weeks"]] for p in points]
        ax.plot(xs, [1e6 / p["steps_per_s"] for p in points], "o-", label="env step (us)")
        ax.plot(xs, [c["compare_s"] for c in matched], "s-", label="compare nav (s)")
        ax.plot(xs, [p["peak_mb"] for p in points], "^--", label="env peak MB")
        ax.plot(xs, [c["peak_mb"] for c in matched], "v--", label="compare peak MB")
        ax.set(xlabel=xlabel, title="env and compare")
    for ax in axes:
        ax.set(xscale="log", yscale="log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as temporary:
        fig.savefig(temporary, format="png", dpi=120)
    plt.close(fig)
    return path


def run(figure: Path | None = None) -> str:
    """Every section as Markdown; with `figure`, the curves written there as PNG."""
    route = [route_point(n) for n in ROUTE_SIZES]
    points = sweep_points()
    env = [measured_point("env", *p) for p in points]
    compare = [measured_point("compare", *p) for p in points]
    sections = [route_section(route), sweep_section(env, compare)]
    if figure is not None:
        sections.append(f"Figure: {plot(route, env, compare, figure).name}")
    return "\n\n".join(sections)


def print_point(kind: str, nodes: int, weeks: int) -> None:
    """Print the measures of `POINTS[kind](nodes, weeks)` and this interpreter's peak memory
    as one JSON line (what `measured_point` runs in a fresh interpreter)."""
    measures = POINTS[kind](nodes, weeks)
    print(json.dumps({**measures, "peak_mb": peak_memory_mb()}))
