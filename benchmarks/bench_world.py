"""The truth draw: `World.traverse` of one robot-day (every edge at each of a day's 1,440
clock cells, asked as edges (1, E) x times (C, 1), as `EdgeTruth.fill` asks it) against
its floor in the same run: drawing the same uniforms (`rng.random((C E, 2))`) and turning
one per query into a normal deviate (`scipy.special.ndtri`), which a generated world's
durations need. Interleaved rounds; the ratio is the draw's time over the floor's within
each round, median [min-max]."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.special import ndtri

from benchmarks.bench_envs import interleaved_rounds
from chronoenv.core.timegrid import DAY
from chronoenv.core.world import World
from chronoenv.data import data_dir
from chronoenv.data.worlds import resolve_world
from chronoenv.utils.markdown import markdown_table

ROUNDS = 5
DAYS_PER_ROUND = 20
# world name: the dataset folder it needs (None: generated)
WORLDS = {"synthetic": None, "witham": "witham_wharf_edges"}


def day_queries(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Every edge (1, E) at the clock cells (C, 1) of the act part's first day."""
    clock = world.clock
    first = clock.index(world.split_time)
    cells = min(int(DAY // clock.step), clock.count - first)
    return np.arange(len(world.edges))[None, :], clock.times[first : first + cells, None]


def seconds_per_day(draw: Callable[[np.random.Generator], object]) -> Callable[[], float]:
    """A run timing `DAYS_PER_ROUND` calls of `draw` (one seeded rng), seconds per call."""

    def run() -> float:
        rng = np.random.default_rng(0)
        start = time.perf_counter()
        for _ in range(DAYS_PER_ROUND):
            draw(rng)
        return (time.perf_counter() - start) / DAYS_PER_ROUND

    return run


def world_row(name: str, world: World) -> list[str]:
    edges, times = day_queries(world)
    queries = edges.size * times.size

    def floor(rng: np.random.Generator) -> None:
        ndtri(rng.random((queries, 2))[:, 1])

    times_of = interleaved_rounds(
        {
            "draw": seconds_per_day(lambda rng: world.traverse(edges, times, rng)),
            "floor": seconds_per_day(floor),
        },
        ROUNDS,
    )
    draw, base = np.array(times_of["draw"]), np.array(times_of["floor"])
    ratios = draw / base
    return [
        f"{name} ({type(world.traversal).__name__}, {edges.size} edges)",
        f"{queries:,}",
        f"{np.median(draw) * 1e3:.2f} [{draw.min() * 1e3:.2f}-{draw.max() * 1e3:.2f}]",
        f"{np.median(base) * 1e3:.2f}",
        f"{np.median(ratios):.2f}x [{ratios.min():.2f}-{ratios.max():.2f}]",
    ]


def run() -> str:
    root = data_dir()
    rows = [
        world_row(name, resolve_world(name))
        for name, needs in WORLDS.items()
        if needs is None or (root / needs).exists()
    ]
    table = markdown_table(
        ["world", "queries", "traverse ms / day", "floor ms", "traverse / floor"], rows
    )
    return f"## The truth draw (one robot-day)\n\n{table}"
