"""The day scheduler: exact DP against brute force over every subset and order, the heuristic
feasible and within bounds, both under time-dependent travel."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.forecast import Forecast
from chronoenv.core.timegrid import TimeGrid
from planners.schedule import (
    TimedTask,
    exact_schedule,
    heuristic_schedule,
    schedule_day,
)
from planners.td_dijkstra import TimeDependentPlanner


def random_planner(seed: int, n: int = 6) -> TimeDependentPlanner:
    """A strongly connected random map whose edge costs change every 10 minutes."""
    rng = np.random.default_rng(seed)
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    for i in range(n):
        graph.add_edge(i, (i + 1) % n)
        graph.add_edge((i + 1) % n, i)
    for u, v in rng.integers(0, n, (n, 2)):
        if u != v:
            graph.add_edge(int(u), int(v))
    m, bins = graph.number_of_edges(), 24
    duration = rng.uniform(30, 300, (m, 1)) * rng.uniform(0.5, 3.0, (m, bins))
    success = rng.choice([0.3, 0.8, 1.0], (m, bins))
    forecast = Forecast(TimeGrid(0.0, 600.0, bins), success, duration, None, "random")
    return TimeDependentPlanner(graph, forecast)


def random_tasks(
    rng: np.random.Generator, count: int, n_nodes: int, slack: float
) -> list[TimedTask]:
    tasks = []
    for _ in range(count):
        opens = float(rng.uniform(0, 6000))
        duration = float(rng.uniform(60, 900))
        closes = opens + duration + float(rng.uniform(0, slack))
        node = int(rng.integers(0, n_nodes))
        tasks.append(TimedTask(node, opens, closes, duration, float(rng.integers(1, 5))))
    return tasks


def timed(planner, tasks, order, start, t0) -> tuple[bool, float, list[float]]:
    """(feasible, end, starts) of running `order`, timed by the planner's point-to-point
    travel: written here, independent of the scheduler's compiled loops."""
    t, at, starts = t0, start, []
    for i in order:
        task = tasks[i]
        begin = max(t + planner.travel_time(at, task.node, t), task.opens)
        if begin + task.duration > task.closes:
            return False, math.inf, starts
        starts.append(begin)
        t, at = begin + task.duration, task.node
    return True, t, starts


def brute_force(planner, tasks, start, t0) -> tuple[float, float]:
    """(best total priority, its earliest end) over every subset in every order."""
    best = (0.0, t0)
    for k in range(1, len(tasks) + 1):
        for order in itertools.permutations(range(len(tasks)), k):
            ok, end, _ = timed(planner, tasks, order, start, t0)
            if not ok:
                continue
            priority = sum(tasks[i].priority for i in order)
            if priority > best[0] + 1e-9 or (abs(priority - best[0]) <= 1e-9 and end < best[1]):
                best = (priority, end)
    return best


def check_schedule(planner, tasks, schedule, start, t0) -> None:
    """The schedule is what it claims: feasible, its times and priority recomputed here."""
    ok, end, starts = timed(planner, tasks, schedule.order, start, t0)
    assert ok and len(set(schedule.order)) == len(schedule.order)
    assert schedule.end == pytest.approx(end)
    assert schedule.starts == pytest.approx(tuple(starts))
    assert schedule.priority == pytest.approx(sum(tasks[i].priority for i in schedule.order))
    for i, begin, finish in zip(schedule.order, schedule.starts, schedule.ends, strict=True):
        assert tasks[i].opens <= begin and finish <= tasks[i].closes + 1e-9


@pytest.mark.parametrize("seed", range(12))
def test_exact_equals_brute_force_and_heuristic_is_feasible_and_bounded(seed):
    rng = np.random.default_rng(seed)
    planner = random_planner(seed)
    count = 4 + seed % 3  # 4 to 6 tasks
    tasks = random_tasks(rng, count, planner.arrays.n_nodes, slack=float(rng.uniform(300, 3000)))
    best_priority, best_end = brute_force(planner, tasks, 0, 0.0)
    exact = exact_schedule(planner, tasks, 0, 0.0)
    check_schedule(planner, tasks, exact, 0, 0.0)
    assert exact.priority == pytest.approx(best_priority)
    assert exact.end == pytest.approx(best_end)
    heuristic = heuristic_schedule(planner, tasks, 0, 0.0)
    check_schedule(planner, tasks, heuristic, 0, 0.0)
    assert heuristic.priority <= exact.priority + 1e-9
    if heuristic.priority == pytest.approx(exact.priority):
        assert heuristic.end >= exact.end - 1e-9


def test_heuristic_is_close_to_the_optimum_on_average():
    ratios = []
    for seed in range(30):
        rng = np.random.default_rng(100 + seed)
        planner = random_planner(seed % 5)
        tasks = random_tasks(rng, 8, planner.arrays.n_nodes, slack=1500.0)
        exact = exact_schedule(planner, tasks, 0, 0.0)
        heuristic = heuristic_schedule(planner, tasks, 0, 0.0)
        check_schedule(planner, tasks, heuristic, 0, 0.0)
        ratios.append(heuristic.priority / exact.priority if exact.priority else 1.0)
    assert min(ratios) >= 0.6
    assert np.mean(ratios) >= 0.95


def test_wide_windows_fit_every_task_and_a_conflict_keeps_the_higher_priority():
    planner = random_planner(0)
    loose = [TimedTask(node, 0.0, 1e6, 60.0, 1.0) for node in range(6)]
    for schedule in (
        exact_schedule(planner, loose, 0, 0.0),
        heuristic_schedule(planner, loose, 0, 0.0),
    ):
        assert sorted(schedule.order) == list(range(6))
    # Two tasks that both need [0, 600] at node 0, where the robot stands.
    clash = [TimedTask(0, 0.0, 600.0, 600.0, 1.0), TimedTask(0, 0.0, 600.0, 600.0, 3.0)]
    for scheduler in (exact_schedule, heuristic_schedule, schedule_day):
        schedule = scheduler(planner, clash, 0, 0.0)
        assert schedule.order == (1,) and schedule.priority == 3.0
        assert schedule.starts == (0.0,) and schedule.end == 600.0
    # Nothing fits: the empty schedule ends where it starts.
    late = [TimedTask(3, 0.0, 1.0, 60.0)]
    empty = exact_schedule(planner, late, 0, 50.0)
    assert empty.order == () and empty.priority == 0.0 and empty.end == 50.0


def test_schedule_day_switches_to_the_heuristic_beyond_the_limit():
    planner = random_planner(1)
    rng = np.random.default_rng(5)
    tasks = random_tasks(rng, 20, planner.arrays.n_nodes, slack=2000.0)
    schedule = schedule_day(planner, tasks, 0, 0.0, exact_limit=10)
    check_schedule(planner, tasks, schedule, 0, 0.0)
    assert schedule.priority > 0
    with pytest.raises(ValueError, match="at most"):
        exact_schedule(planner, tasks, 0, 0.0)


def test_task_validation():
    with pytest.raises(ValueError, match="closes"):
        TimedTask(0, 10.0, 5.0, 1.0)
    with pytest.raises(ValueError, match="duration"):
        TimedTask(0, 0.0, 5.0, -1.0)
    with pytest.raises(ValueError, match="priority"):
        TimedTask(0, 0.0, 5.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        TimedTask(0, 0.0, math.inf, 1.0)
    with pytest.raises(ValueError, match="tasks\\[0\\]"):
        exact_schedule(random_planner(0), [(0, 0.0, 1.0, 1.0)], 0, 0.0)
