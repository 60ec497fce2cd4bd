"""A seeded generator of office-like worlds: the built-in default world of chronoenv.

The office is a corridor spine of nodes `Corridor<i>` (6 m apart) with rooms `Room<j>`
attached alternately above and below it, room j at corridor node j // 2. Every directed edge
goes both ways; each room's two edges share one door. The truth is precomputed per minute
from `np.random.default_rng(seed)` (queries are table look-ups); only the act-part traversal
noise comes from the caller's rng.

- Doors: on weekdays open from an opening to a closing hour (drawn per door, 7:00-9:30 and
  16:30-19:00), most closed for a lunch hour (start and length per door), some closed for
  a weekly meeting, a few open on Saturday mornings; rare random flips (about three per door
  and week, 5-60 min) model forgotten or propped doors.
- People per node: Poisson counts around a rate. Rooms hold their occupants while their door
  is scheduled open (and a meeting crowd while it is closed for one); corridors peak at
  arrival (8:45), lunch (12:30) and departure (17:15); weekends are quiet. Rare crowd events
  (about 1.5 a week, 8-15 people for 20-90 min at one corridor node) add to the counts.
- Traversal: an edge of length L takes L / 0.5 m/s times (1 + 0.12 c), with c the people at
  its two ends; it succeeds with probability 0.97 exp(-max(0, c - 6) / 3), and never through
  a closed door. Durations carry log-normal noise (log-sd 0.15, mean 1).
- Learn-part observations: each edge is attempted at Poisson times (every `attempt_interval`
  seconds on average) with outcomes drawn from the same rule; people are seen every minute.
"""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np

from chronoenv.checks import integer, positive_number
from chronoenv.processes import Doors, GriddedTraversal, GridTable, lognormal_factor
from chronoenv.timegrid import DAY, HOUR, MONDAY_ORIGIN, WEEK, TimeGrid, seconds_of_week
from chronoenv.world import NOMINAL_SPEED, World

MINUTE = 60.0
CORRIDOR_SPACING = 6.0
DURATION_NOISE = 0.15
CROWD_SLOWDOWN = 0.12
BASE_SUCCESS = 0.97
CROWD_LIMIT, CROWD_SCALE = 6.0, 3.0

__all__ = ["default_world", "synthetic_door_series", "synthetic_world"]


def default_world() -> World:
    """The built-in world: `synthetic_world()` with its defaults (8 rooms, 3 weeks)."""
    return synthetic_world()


def synthetic_world(
    seed: int = 0,
    n_rooms: int = 8,
    weeks: int = 3,
    learn_weeks: int = 2,
    start: float = MONDAY_ORIGIN,
    attempt_interval: float = 900.0,
) -> World:
    """An office of `n_rooms` rooms over `weeks` weeks from `start`, the first `learn_weeks`
    of which are the learn part. The same arguments give the same world.
    """
    integer(n_rooms, "n_rooms", 1)
    integer(weeks, "weeks", 2)
    integer(learn_weeks, "learn_weeks", 1)
    if learn_weeks >= weeks:
        raise ValueError(f"learn_weeks ({learn_weeks}) must be less than weeks ({weeks})")
    positive_number(attempt_interval, "attempt_interval")
    rng = np.random.default_rng(seed)
    graph, door_of_edge = _office_map(n_rooms, rng)
    clock = TimeGrid(start, MINUTE, weeks * WEEK // int(MINUTE))
    day, hour = _day_and_hour(clock.times)
    schedule = _DoorSchedule(rng, n_rooms)
    doors = schedule.states(rng, day, hour)
    people = _people(rng, graph, schedule, day, hour)
    edges = list(graph.edges)
    lengths = np.array([graph.edges[e]["length"] for e in edges])
    node_index = {node: i for i, node in enumerate(graph.nodes)}
    ends = np.array([[node_index[u], node_index[v]] for u, v in edges])
    crowd = people[ends[:, 0]] + people[ends[:, 1]]
    mean_duration = (lengths / NOMINAL_SPEED)[:, None] * (1 + CROWD_SLOWDOWN * crowd)
    success_probability = BASE_SUCCESS * np.exp(-np.maximum(0.0, crowd - CROWD_LIMIT) / CROWD_SCALE)
    attempts = _attempts(rng, clock, success_probability, mean_duration, attempt_interval)
    return World(
        graph,
        span=(clock.start, clock.end),
        split_time=clock.start + learn_weeks * WEEK,
        traversal=GriddedTraversal(
            clock, success_probability, mean_duration, attempts, DURATION_NOISE
        ),
        people=GridTable(clock, people),
        doors=Doors(GridTable(clock, doors), door_of_edge),
        name=f"synthetic(seed={seed}, rooms={n_rooms}, weeks={weeks})",
    )


def synthetic_door_series(
    weeks: int = 10, seed: int = 0, start: float = MONDAY_ORIGIN
) -> tuple[np.ndarray, np.ndarray]:
    """(times, states) of one generated door, per minute over `weeks` weeks; 1 = open."""
    integer(weeks, "weeks", 1)
    rng = np.random.default_rng(seed)
    times = TimeGrid(start, MINUTE, weeks * WEEK // int(MINUTE)).times
    day, hour = _day_and_hour(times)
    states = _DoorSchedule(rng, 1).states(rng, day, hour)[0]
    return times, states.astype(np.float64)


def _day_and_hour(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Day of the week (0 = Monday) and hour of the day (float) of each time."""
    week_seconds = seconds_of_week(times)
    return (week_seconds // DAY).astype(np.int64), (week_seconds % DAY) / HOUR


def _office_map(n_rooms: int, rng: np.random.Generator) -> tuple[nx.DiGraph, np.ndarray]:
    """The graph and each edge's door index (-1 for corridor edges)."""
    n_corridor = max(1, math.ceil(n_rooms / 2))
    graph = nx.DiGraph()
    corridor = [f"Corridor{i}" for i in range(n_corridor)]
    rooms = [f"Room{j}" for j in range(n_rooms)]
    for i, name in enumerate(corridor):
        graph.add_node(name, pos=(CORRIDOR_SPACING * i, 0.0), kind="corridor")
    depths = rng.uniform(3.0, 5.0, n_rooms)
    for j, name in enumerate(rooms):
        side = 1.0 if j % 2 == 0 else -1.0
        graph.add_node(name, pos=(CORRIDOR_SPACING * (j // 2), side * depths[j]), kind="room")
    for a, b in itertools.pairwise(corridor):
        graph.add_edge(a, b, length=CORRIDOR_SPACING)
        graph.add_edge(b, a, length=CORRIDOR_SPACING)
    for j, name in enumerate(rooms):
        graph.add_edge(corridor[j // 2], name, length=float(depths[j]), door=j)
        graph.add_edge(name, corridor[j // 2], length=float(depths[j]), door=j)
    door_of_edge = np.array([door for _, _, door in graph.edges(data="door", default=-1)])
    return graph, door_of_edge


class _DoorSchedule:
    """Per-door weekly schedule parameters, as (n_doors, 1) columns."""

    def __init__(self, rng: np.random.Generator, n: int):
        column = (n, 1)
        self.opens = rng.uniform(7.0, 9.5, column)
        self.closes = rng.uniform(16.5, 19.0, column)
        self.lunch_start = rng.uniform(11.5, 13.0, column)
        self.lunch_length = np.where(rng.random(column) < 0.7, rng.uniform(0.5, 1.0, column), 0)
        self.meeting_day = rng.integers(0, 5, column)
        self.meeting_start = rng.uniform(9.0, 15.0, column)
        self.meeting_length = np.where(rng.random(column) < 0.5, rng.uniform(1.0, 2.0, column), 0)
        self.saturday_opens = rng.uniform(9.0, 11.0, column)
        self.saturday_closes = np.where(
            rng.random(column) < 0.3, rng.uniform(12.0, 15.0, column), 0
        )

    def working(self, day: np.ndarray, hour: np.ndarray) -> np.ndarray:
        """(n_doors, n_times): the occupants are in and the door is open."""
        weekday = (day < 5) & (hour >= self.opens) & (hour < self.closes)
        lunch = (hour >= self.lunch_start) & (hour < self.lunch_start + self.lunch_length)
        saturday = (day == 5) & (hour >= self.saturday_opens) & (hour < self.saturday_closes)
        return (weekday & ~lunch & ~self.meeting(day, hour)) | saturday

    def meeting(self, day: np.ndarray, hour: np.ndarray) -> np.ndarray:
        return (
            (day == self.meeting_day)
            & (hour >= self.meeting_start)
            & (hour < self.meeting_start + self.meeting_length)
        )

    def states(self, rng: np.random.Generator, day: np.ndarray, hour: np.ndarray) -> np.ndarray:
        """Door open (bool, n_doors x n_times): the schedule with rare random flips."""
        scheduled = self.working(day, hour)
        n_doors, n_times = scheduled.shape
        weeks = n_times * MINUTE / WEEK
        flips = _intervals(rng, n_doors, n_times, rate=3.0 * weeks, minutes=(5, 60))
        return scheduled ^ (flips > 0)


def _intervals(
    rng: np.random.Generator,
    rows: int,
    n_times: int,
    rate: float,
    minutes: tuple[int, int],
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """(rows, n_times): the summed weights of Poisson(rate) random intervals per row."""
    count = rng.poisson(rate, rows)
    row = np.repeat(np.arange(rows), count)
    begin = rng.integers(0, n_times, row.shape[0])
    end = np.minimum(begin + rng.integers(*minutes, row.shape[0], endpoint=True), n_times)
    weight = np.ones(row.shape[0]) if weights is None else weights[row]
    delta = np.zeros((rows, n_times + 1))
    np.add.at(delta, (row, begin), weight)
    np.add.at(delta, (row, end), -weight)
    return np.cumsum(delta, axis=1)[:, :n_times]


def _bump(hour: np.ndarray, centre: float, width: float) -> np.ndarray:
    return np.exp(-0.5 * ((hour - centre) / width) ** 2)


def _people(
    rng: np.random.Generator,
    graph: nx.DiGraph,
    schedule: _DoorSchedule,
    day: np.ndarray,
    hour: np.ndarray,
) -> np.ndarray:
    """Poisson people counts per node and minute (float, n_nodes x n_times)."""
    is_room = np.array([kind == "room" for _, kind in graph.nodes(data="kind")])
    n_rooms, n_corridor = int(is_room.sum()), int((~is_room).sum())
    occupants = rng.uniform(0.5, 2.5, (n_rooms, 1))
    meeting_size = rng.uniform(3.0, 6.0, (n_rooms, 1))
    room_rate = 0.05 + occupants * schedule.working(day, hour)
    room_rate = room_rate + meeting_size * schedule.meeting(day, hour)
    busy = _bump(hour, 8.75, 0.5) * 2.5 + _bump(hour, 12.5, 0.4) * 3.0 + _bump(hour, 17.25, 0.6)
    daytime = 0.3 / (1 + np.exp(-(hour - 7.5) * 3)) / (1 + np.exp((hour - 19) * 3))
    corridor_profile = (busy + daytime) * np.where(day < 5, 1.0, 0.1)
    corridor_scale = rng.uniform(0.5, 1.5, (n_corridor, 1))
    rate = np.empty((is_room.shape[0], day.shape[0]))
    rate[is_room] = room_rate
    rate[~is_room] = 0.05 + corridor_scale * corridor_profile
    weeks = day.shape[0] * MINUTE / WEEK
    crowd_size = rng.uniform(8.0, 15.0, n_corridor)
    rate[~is_room] += _intervals(
        rng,
        n_corridor,
        day.shape[0],
        rate=1.5 * weeks / n_corridor,
        minutes=(20, 90),
        weights=crowd_size,
    )
    return rng.poisson(rate).astype(np.float64)


def _attempts(
    rng: np.random.Generator,
    clock: TimeGrid,
    success_probability: np.ndarray,
    mean_duration: np.ndarray,
    attempt_interval: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(edge, time, duration, success) of Poisson attempts on every edge over the clock."""
    n_edges = success_probability.shape[0]
    count = rng.poisson((clock.end - clock.start) / attempt_interval, n_edges)
    edges = np.repeat(np.arange(n_edges), count)
    times = rng.uniform(clock.start, clock.end, edges.shape[0])
    bins = clock.index(times)
    uniforms = rng.random((edges.shape[0], 2))
    success = uniforms[:, 0] < success_probability[edges, bins]
    noise = lognormal_factor(uniforms[:, 1], DURATION_NOISE)
    return edges, times, mean_duration[edges, bins] * noise, success
