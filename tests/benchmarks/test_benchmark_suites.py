"""Every suite `python -m benchmarks.run` runs can be imported (a broken import stops the run),
and the scaling suite's maps, baseline and measures do what they say."""

import importlib

import networkx as nx
import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from benchmarks.run import SUITES


@pytest.mark.parametrize("suite", SUITES)
def test_each_benchmark_suite_imports_and_has_run(suite):
    assert callable(importlib.import_module(f"benchmarks.{suite}").run)


def test_office_graph_is_a_planar_connected_map_of_degree_about_three():
    from benchmarks.bench_scaling import office_graph

    graph = office_graph(1_000, seed=3)
    degrees = np.array([d for _, d in graph.out_degree()])
    assert graph.number_of_nodes() == 1_000
    assert nx.is_strongly_connected(graph)
    assert all(graph.edges[v, u]["length"] == length for u, v, length in graph.edges(data="length"))
    assert 3.0 <= degrees.mean() <= 3.5 and degrees.max() <= 4
    assert nx.check_planarity(graph.to_undirected())[0]


def test_td_search_on_a_constant_forecast_gives_scipys_static_distances():
    """With costs that never change, waiting is worthless: the TD earliest arrivals are
    scipy's Dijkstra distances on the same weights (the benchmark's baseline)."""
    from benchmarks.bench_scaling import daily_forecast, office_graph, static_csgraph
    from chronoenv.core.forecast import Forecast
    from planners import TimeDependentPlanner

    graph = office_graph(300, seed=1)
    daily = daily_forecast(graph)
    constant = Forecast(
        daily.grid,
        np.repeat(daily.success[:, :1], daily.grid.count, axis=1),
        np.repeat(daily.duration[:, :1], daily.grid.count, axis=1),
        None,
        "constant",
    )
    start = daily.grid.start + 1234.0
    for source in (0, 17, 299):
        arrival = TimeDependentPlanner(graph, constant).arrival_times(source, start)
        reference = dijkstra(static_csgraph(graph, constant), indices=source)
        np.testing.assert_allclose(arrival - start, reference, rtol=1e-9, atol=1e-6)


def test_growth_exponent_of_a_power_law():
    from benchmarks.bench_scaling import growth_exponent

    sizes = np.array([100, 1_000, 10_000, 100_000])
    assert growth_exponent(sizes, 3e-7 * sizes**1.5) == pytest.approx(1.5)


def test_ratio_range_is_the_median_and_range_of_the_ratios_within_rounds():
    from benchmarks.bench_scaling import ratio_range

    assert ratio_range(np.array([2.0, 4.0, 6.0]), np.array([1.0, 1.0, 2.0])) == "3.00x [2.00-4.00]"


def test_scaling_world_logs_about_one_attempt_per_edge_and_hour_of_the_learn_weeks():
    from benchmarks.bench_scaling import ATTEMPT_INTERVAL, scaling_world

    world = scaling_world(50, learn_weeks=2)
    assert len(world.nodes) == 50
    assert world.split_time - world.span[0] == 2 * 7 * 86400
    per_edge = [len(world.traversal.samples(e, *world.learn_span)[0]) for e in range(60)]
    expected = 2 * 7 * 86400 / ATTEMPT_INTERVAL  # 336 (Poisson: sd about 18)
    assert abs(np.mean(per_edge) - expected) < 0.05 * expected


def test_peak_memory_is_at_least_the_resident_memory_now():
    from benchmarks.bench_scaling import peak_memory_mb
    from benchmarks.soak import rss_mb

    assert peak_memory_mb() >= rss_mb() - 1.0  # pages of /proc reads may come between


def test_scaling_figure_is_written_as_png(tmp_path):
    from benchmarks.bench_scaling import plot

    route = [
        {
            "nodes": n,
            "edges": 3 * n,
            "td_all": np.array([n * 1e-7]),
            "td_route": np.array([n * 5e-8]),
            "scipy": np.array([n * 1e-7]),
        }
        for n in (100, 1_000)
    ]
    points = [(20, 1), (200, 1), (20, 10)]
    env = [{"nodes": n, "weeks": w, "steps_per_s": 1e4 / n, "peak_mb": 300.0} for n, w in points]
    compare = [{"nodes": n, "weeks": w, "compare_s": n / 10, "peak_mb": 400.0} for n, w in points]
    path = plot(route, env, compare, tmp_path / "scaling.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["scaling.png"]  # no temporary left


@pytest.mark.slow
def test_a_scaling_point_runs_in_its_own_interpreter():
    from benchmarks.bench_scaling import measured_point

    point = measured_point("env", 20, 1)
    assert point["nodes"] == 20 and point["weeks"] == 1
    assert point["steps_per_s"] > 0 and point["cartpole_steps_per_s"] > 0
    assert 50 < point["peak_mb"] < 4_000


def test_vector_runs_take_valid_actions_and_the_warm_up_draws_every_truth_day():
    from benchmarks.bench_envs import VectorRun, draw_every_truth_day
    from chronoenv.envs.topo_nav import INVALID_ACTION
    from chronoenv.envs.vector_topo_nav import VectorTopoNavEnv

    config = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}
    env = VectorTopoNavEnv(4, config=config)
    outcomes = []
    step = env.step
    env.step = lambda actions: outcomes.append(step(actions)[4]["outcome"])
    run = VectorRun(env, steps=50)
    assert run.rate() > 0
    assert len(outcomes) == 50 and INVALID_ACTION not in np.concatenate(outcomes)
    draw_every_truth_day(env)
    assert env.truth.filled.all()


def test_the_truth_draw_row_asks_every_edge_at_the_act_parts_first_day_of_cells():
    from tiny_maps import tiny_map_world

    from benchmarks.bench_world import day_queries

    world = tiny_map_world()
    edges, times = day_queries(world)
    assert edges.tolist() == [[0, 1, 2]]
    assert times.shape == (1440, 1)  # the act part is the second (and last) day
    np.testing.assert_array_equal(times[:, 0], world.split_time + 60.0 * np.arange(1440))
