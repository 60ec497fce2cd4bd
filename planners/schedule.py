"""A day of tasks: which to do, in what order, with time windows, under time-dependent travel.

A `TimedTask` sits at a map node and must run for `duration` seconds entirely inside its
window [opens, closes]; the robot may wait (for the window to open, or anywhere on the way). Travel
between task nodes is the planner's earliest arrival (time-dependent, waits included), so
arriving earlier never makes the rest of a schedule later (FIFO). A schedule is judged by
the total priority of the tasks it completes, then by its end time (earlier is better).

- `exact_schedule`: dynamic programming over subsets. For each (set of tasks done, last
  task) it keeps the earliest end time; by FIFO that state dominates every later one, so
  the optimum is exact. O(2^n n) searches on the map; for up to about 12 tasks.
- `heuristic_schedule`: insertion (tasks by priority, each at its best feasible position)
  then local search: insert left-out tasks, swap a task for a left-out one of higher
  priority, relocate tasks to end earlier; each accepted move strictly improves.
- `schedule_day`: exact up to `exact_limit` tasks, the heuristic beyond.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numba
import numpy as np

from planners.td_dijkstra import (
    NO_GOAL,
    SearchGraph,
    TimeDependentPlanner,
    checked_time,
    earliest_arrivals,
    search_scratch,
)

MAX_EXACT_TASKS = 14
# Priorities that differ by less than this (relative) are equal: the end time decides.
_PRIORITY_TOLERANCE = 1e-9


@dataclass(frozen=True)
class TimedTask:
    """Run `duration` seconds at `node` inside [opens, closes]; worth `priority` if done."""

    node: Hashable
    opens: float
    closes: float
    duration: float
    priority: float = 1.0

    def __post_init__(self):
        for name in ("opens", "closes", "duration", "priority"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise ValueError(f"task {name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"task {name} must be finite, got {value!r}")
        if self.duration < 0:
            raise ValueError(f"task duration must be >= 0 seconds, got {self.duration!r}")
        if self.closes < self.opens:
            raise ValueError(f"task window closes ({self.closes}) before it opens ({self.opens})")
        if self.priority <= 0:
            raise ValueError(f"task priority must be positive, got {self.priority!r}")


@dataclass(frozen=True)
class Schedule:
    """Tasks `order` (indices into the task list) run from `starts` to `ends`."""

    start_node: int
    start_time: float
    order: tuple[int, ...]
    starts: tuple[float, ...]
    ends: tuple[float, ...]
    priority: float

    @property
    def end(self) -> float:
        """When the last task ends (the start time for an empty schedule)."""
        return self.ends[-1] if self.ends else self.start_time


class _TaskArrays:
    """Tasks as arrays for the compiled loops, with the planner's tables."""

    def __init__(self, planner: TimeDependentPlanner, tasks: Sequence[TimedTask], start: Hashable):
        if not isinstance(planner, TimeDependentPlanner):
            raise ValueError(f"planner must be a TimeDependentPlanner, got {type(planner)}")
        tasks = list(tasks)
        for i, task in enumerate(tasks):
            if not isinstance(task, TimedTask):
                raise ValueError(f"tasks[{i}] must be a TimedTask, got {type(task).__name__}")
        index_of = planner.arrays.index_of_node
        self.planner = planner
        self.tasks = tasks
        self.start = index_of(start)
        self.node = np.array([index_of(t.node) for t in tasks], dtype=np.int64)
        self.opens = np.array([t.opens for t in tasks], dtype=np.float64)
        self.closes = np.array([t.closes for t in tasks], dtype=np.float64)
        self.duration = np.array([t.duration for t in tasks], dtype=np.float64)
        self.priority = np.array([t.priority for t in tasks], dtype=np.float64)
        self.graph = tuple(planner.search_graph)  # a plain tuple: see `CompiledGraph`

    def end_of(self, order: Sequence[int], start_time: float) -> float:
        """End time of running `order` (task indices), inf if a window is missed."""
        return _sequence_end(
            self.graph,
            self.node,
            self.opens,
            self.closes,
            self.duration,
            np.asarray(order, dtype=np.int64),
            self.start,
            start_time,
        )

    def schedule(self, order: Sequence[int], start_time: float) -> Schedule:
        starts, ends, t, node = [], [], start_time, self.start
        for i in order:
            arrival = t + self.planner.travel_time(node, int(self.node[i]), t)
            begin = max(arrival, float(self.opens[i]))
            t = begin + float(self.duration[i])
            starts.append(begin)
            ends.append(t)
            node = int(self.node[i])
        total = float(self.priority[list(order)].sum()) if order else 0.0
        return Schedule(self.start, start_time, tuple(order), tuple(starts), tuple(ends), total)


@numba.njit(cache=True)
def _sequence_end(graph_values, node, opens, closes, duration, order, start_node, start_time):
    graph = SearchGraph(*graph_values)
    scratch = search_scratch(graph)
    t, at = start_time, start_node
    for i in order:
        earliest_arrivals(graph, at, t, node[i], scratch)
        t = max(scratch.arrival[node[i]], opens[i]) + duration[i]
        if not t <= closes[i]:
            return np.inf
        at = node[i]
    return t


@numba.njit(cache=True)
def _subset_ends(graph_values, node, opens, closes, duration, start, t0):
    """ends[mask, last]: earliest end of doing the tasks of `mask` ending with `last` (inf if
    infeasible); previous[mask, last]: the task before `last` (-1 for the first).
    """
    graph = SearchGraph(*graph_values)
    n = node.shape[0]
    ends = np.full((1 << n, n), np.inf)
    previous = np.full((1 << n, n), -1, dtype=np.int64)
    scratch = search_scratch(graph)
    arrival = scratch.arrival
    earliest_arrivals(graph, start, t0, NO_GOAL, scratch)
    for i in range(n):
        end = max(arrival[node[i]], opens[i]) + duration[i]
        if end <= closes[i]:
            ends[1 << i, i] = end
    for mask in range(1, 1 << n):
        for last in range(n):
            t = ends[mask, last]
            if not t < np.inf:
                continue
            earliest_arrivals(graph, node[last], t, NO_GOAL, scratch)
            for nxt in range(n):
                bit = 1 << nxt
                if mask & bit:
                    continue
                end = max(arrival[node[nxt]], opens[nxt]) + duration[nxt]
                if end <= closes[nxt] and end < ends[mask | bit, nxt]:
                    ends[mask | bit, nxt] = end
                    previous[mask | bit, nxt] = last
    return ends, previous


def _better(priority: float, end: float, best_priority: float, best_end: float) -> bool:
    """Lexicographically better: more priority, then an earlier end."""
    scale = _PRIORITY_TOLERANCE * max(1.0, abs(best_priority))
    if priority > best_priority + scale:
        return True
    return priority >= best_priority - scale and end < best_end


def exact_schedule(
    planner: TimeDependentPlanner, tasks: Sequence[TimedTask], start: Hashable, start_time: float
) -> Schedule:
    """The optimal schedule (most priority, then earliest end) by DP over subsets."""
    arrays = _TaskArrays(planner, tasks, start)
    n = len(arrays.tasks)
    if n > MAX_EXACT_TASKS:
        raise ValueError(
            f"{n} tasks: the exact scheduler takes at most {MAX_EXACT_TASKS} "
            "(use heuristic_schedule or schedule_day)"
        )
    start_time = checked_time(start_time)
    if n == 0:
        return arrays.schedule((), start_time)
    ends, previous = _subset_ends(
        arrays.graph,
        arrays.node,
        arrays.opens,
        arrays.closes,
        arrays.duration,
        arrays.start,
        start_time,
    )
    masks = np.arange(1 << n)
    in_mask = (masks[:, None] >> np.arange(n)) & 1
    priority = in_mask @ arrays.priority
    best_end = ends.min(axis=1)
    feasible = np.isfinite(best_end)
    if not feasible.any():
        return arrays.schedule((), start_time)
    top = priority[feasible].max()
    ties = feasible & (priority >= top - _PRIORITY_TOLERANCE * max(1.0, abs(top)))
    mask = int(np.flatnonzero(ties)[np.argmin(best_end[ties])])
    last = int(np.argmin(ends[mask]))
    order = []
    while last >= 0:
        order.append(last)
        mask, last = mask & ~(1 << last), int(previous[mask, last])
    return arrays.schedule(tuple(reversed(order)), start_time)


def heuristic_schedule(
    planner: TimeDependentPlanner,
    tasks: Sequence[TimedTask],
    start: Hashable,
    start_time: float,
    max_rounds: int = 50,
) -> Schedule:
    """Insertion then local search (see the module doc); at most `max_rounds` rounds."""
    arrays = _TaskArrays(planner, tasks, start)
    start_time = checked_time(start_time)
    search = _LocalSearch(arrays, start_time)
    by_priority = sorted(
        range(len(arrays.tasks)), key=lambda i: (-arrays.priority[i], arrays.closes[i])
    )
    for i in by_priority:
        search.insert(i)
    for _ in range(max_rounds):
        improved = search.insert_left_out()
        improved |= search.swap_in_left_out()
        improved |= search.relocate()
        if not improved:
            break
    return arrays.schedule(tuple(search.order), start_time)


class _LocalSearch:
    """The current order, its end and priority, and the improving moves."""

    def __init__(self, arrays: _TaskArrays, start_time: float):
        self.arrays = arrays
        self.start_time = start_time
        self.order: list[int] = []
        self.end = start_time
        self.priority = 0.0

    def _best_insertion(self, order: list[int], task: int) -> tuple[float, list[int] | None]:
        best_end, best = math.inf, None
        for position in range(len(order) + 1):
            candidate = [*order[:position], task, *order[position:]]
            end = self.arrays.end_of(candidate, self.start_time)
            if end < best_end:
                best_end, best = end, candidate
        return best_end, best

    def _accept(self, order: list[int], end: float) -> bool:
        priority = float(self.arrays.priority[order].sum()) if order else 0.0
        if not _better(priority, end, self.priority, self.end):
            return False
        self.order, self.end, self.priority = order, end, priority
        return True

    def insert(self, task: int) -> bool:
        end, order = self._best_insertion(self.order, task)
        return order is not None and self._accept(order, end)

    def left_out(self) -> list[int]:
        done = set(self.order)
        left = [i for i in range(len(self.arrays.tasks)) if i not in done]
        return sorted(left, key=lambda i: -self.arrays.priority[i])

    def insert_left_out(self) -> bool:
        improved = False
        for task in self.left_out():
            improved |= self.insert(task)
        return improved

    def swap_in_left_out(self) -> bool:
        improved = False
        for task in self.left_out():
            for removed in list(self.order):
                if self.arrays.priority[task] <= self.arrays.priority[removed]:
                    continue
                rest = [i for i in self.order if i != removed]
                end, order = self._best_insertion(rest, task)
                if order is not None and self._accept(order, end):
                    improved = True
                    break
        return improved

    def relocate(self) -> bool:
        improved = False
        for task in list(self.order):
            rest = [i for i in self.order if i != task]
            end, order = self._best_insertion(rest, task)
            if order is not None and self._accept(order, end):
                improved = True
        return improved


def schedule_day(
    planner: TimeDependentPlanner,
    tasks: Sequence[TimedTask],
    start: Hashable,
    start_time: float,
    exact_limit: int = 10,
) -> Schedule:
    """`exact_schedule` for up to `exact_limit` tasks, `heuristic_schedule` beyond."""
    if not 0 <= exact_limit <= MAX_EXACT_TASKS:
        raise ValueError(f"exact_limit must be in 0..{MAX_EXACT_TASKS}, got {exact_limit!r}")
    if len(tasks) <= exact_limit:
        return exact_schedule(planner, tasks, start, start_time)
    return heuristic_schedule(planner, tasks, start, start_time)
