"""A seeded generator of office buildings: the built-in default world of chronoenv.

The building is made so that time matters in every task: there is more than one way between
most places, and which way is fastest, or open at all, changes with the hour and the day.

Map (`synthetic_world(n_rooms=8)`: 6 corridor nodes, 8 rooms, 3 special places):
- Two wings joined at both ends: a loop corridor of `Corridor<i>` nodes 6 m apart, the south
  wing at y = 0 (Corridor0 in the west) and the north wing at y = 12 m, joined by a west
  link and an east link (12 m). The east link has a fire door.
- `Room<j>` hang off the wings' segments in turn (room j on segment j mod S of the S wing
  segments): the first S outside the loop, the next S inside it (the courtyard side), and
  so on. Rooms outside are labs with two doors, one at each end of their segment: a lab is
  a bypass of its corridor segment. Rooms inside are offices with one door.
- `Entrance` (no door) at Corridor0, `Kitchen` (one door) on the south wing, and `Meeting`,
  a meeting room east of the east link with a door onto each wing: a bypass of the fire door.
Every edge goes both ways; the two directions of a doorway share one door.

Doors (open = True), per minute:
- offices and labs: on weekdays open from an opening to a closing hour (drawn per room,
  7:00-9:30 and 16:30-19:00), most closed for a lunch hour, some for a weekly meeting, a few
  open on Saturday mornings; rare random flips (about three per door and week, 5-60 min).
  Both doors of a lab follow the lab's schedule (their flips differ).
- the fire door: held open on weekdays 7:00-19:00, except Tuesday and Thursday 13:30-16:00
  (released for the contractors' works: a weekly rhythm a daily model cannot see).
- the kitchen: open on weekdays 7:00-19:00 but for its cleaning, 14:00-14:10 every day.
- the meeting room: open on weekdays 7:00-19:00, closed while a meeting is held: Monday
  9:00-10:00 (all hands), Wednesday 14:00-15:00 and a stand-up 9:30-9:45 Tuesday to Friday.

People per node: Poisson counts around a rate. Offices and labs hold their occupants while
open. The entrance peaks at arrival (8:45) and departure (17:15), the kitchen at the coffee
breaks (10:30, 15:00) and lunch (12:00-13:30), the meeting room during its meetings
(8-12 people on Monday, 5 on Wednesday, 4 at the stand-up), corridors a little all day;
weekends are quiet. Rare crowd events (about one a week, 8-15 people for 20-90 min at one
corridor node) add to the counts.

Crowds on corridor segments (people in the corridor between two nodes, beyond those at its
ends): a lunch queue on the segment east of the kitchen (weekdays 12:00-13:00, 12 people),
the arrival and departure rush on the segment from the entrance (8:30-9:15 and
17:00-17:30, 9 people), and people waiting for the Monday all-hands on the north wing's
segments (8:50-9:05 and 10:00-10:10, 10 people). A daily cleaning round blocks each
corridor segment for 10 minutes in turn from 10:00 (one after the other around the loop),
and the west link is blocked for a wet-floor clean on Fridays 14:00-14:45.

Traversal: an edge of length L takes L / 0.5 m/s times (1 + 0.12 c), with c the people at
its two ends plus the crowd on it; it succeeds with probability 0.97 exp(-max(0, c - 6) / 3)
(0.05 of that while cleaned), and never through a closed door. Successful durations carry
log-normal noise (log-sd 0.15, mean 1). A failed attempt takes `FAILURE_TIMEOUT` = 60 s: the
robot waits that long at a closed door or a blocked corridor before it gives up.

Learn-part observations: each edge is attempted at Poisson times (every `attempt_interval`
seconds on average) with outcomes drawn from the same rule; people are seen every minute.
The truth is precomputed per minute from `np.random.default_rng(seed)` (queries are table
look-ups); only the act-part traversal noise comes from the caller's rng.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import networkx as nx
import numpy as np

from chronoenv.core.processes import Doors, GriddedTraversal, GridTable, lognormal_factor
from chronoenv.core.timegrid import DAY, HOUR, MONDAY_ORIGIN, WEEK, TimeGrid, seconds_of_week
from chronoenv.core.world import NOMINAL_SPEED, World, checked_timezone
from chronoenv.utils.checks import finite_number, integer, positive_number

# The person routine the generated office carries (`World.person`; the routine itself is
# `chronoenv.data.synthetic_person`), named in world folders exported from it.
SYNTHETIC_PERSON = "synthetic"

MINUTE = 60.0
CORRIDOR_SPACING = 6.0
WING_DISTANCE = 12.0
FAILURE_TIMEOUT = 60.0
DURATION_NOISE = 0.15
CROWD_SLOWDOWN = 0.12
BASE_SUCCESS = 0.97
CROWD_LIMIT, CROWD_SCALE = 6.0, 3.0
CLEANING_SUCCESS = 0.05
CLEANING_MINUTES = 10.0
# Caps on the builder's arguments: beyond them the per-minute tables would not fit memory.
MAX_ROOMS = 40
MAX_WEEKS = 52
MIN_ATTEMPT_INTERVAL = 60.0

ENTRANCE, KITCHEN, MEETING = "Entrance", "Kitchen", "Meeting"
# The generator's version: results computed on an older building (the corridor office of
# version 1) must not be taken for this one's.
GENERATOR_VERSION = 2

__all__ = [
    "ENTRANCE",
    "FAILURE_TIMEOUT",
    "GENERATOR_VERSION",
    "KITCHEN",
    "MEETING",
    "day_and_hour",
    "default_world",
    "synthetic_door_series",
    "synthetic_world",
    "within",
]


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
    timezone: str = "UTC",
) -> World:
    """An office building with `n_rooms` rooms (at most `MAX_ROOMS`) over `weeks` weeks (at
    most `MAX_WEEKS`) from `start`, the first `learn_weeks` of which are the learn part; each
    edge is attempted every `attempt_interval` seconds on average (at least 60). The
    schedules (doors open at 07:30, ...) are of the local clock of `timezone`, the world's
    time zone. The same arguments give the same world.
    """
    _capped(integer(n_rooms, "n_rooms", 1), "n_rooms", MAX_ROOMS)
    _capped(integer(weeks, "weeks", 2), "weeks", MAX_WEEKS)
    _capped(integer(learn_weeks, "learn_weeks", 1), "learn_weeks", MAX_WEEKS)
    if learn_weeks >= weeks:
        raise ValueError(f"learn_weeks ({learn_weeks}) must be less than weeks ({weeks})")
    if positive_number(attempt_interval, "attempt_interval") < MIN_ATTEMPT_INTERVAL:
        raise ValueError(
            f"attempt_interval must be at least {MIN_ATTEMPT_INTERVAL:g} seconds, got "
            f"{attempt_interval!r}"
        )
    finite_number(start, "start")
    checked_timezone(timezone)
    rng = np.random.default_rng(seed)
    building = _Building(n_rooms, rng)
    graph = building.graph
    clock = TimeGrid(start, MINUTE, weeks * WEEK // int(MINUTE))
    day, hour = day_and_hour(clock.times, timezone)
    schedule = _RoomSchedule(rng, n_rooms)
    doors = _door_states(rng, building, schedule, (day, hour))
    people = _people(rng, building, schedule, (day, hour))
    edges = list(graph.edges)
    lengths = np.array([graph.edges[e]["length"] for e in edges])
    node_index = {node: i for i, node in enumerate(graph.nodes)}
    ends = np.array([[node_index[u], node_index[v]] for u, v in edges])
    crowd = people[ends[:, 0]] + people[ends[:, 1]] + _segment_crowds(building, edges, day, hour)
    mean_duration = (lengths / NOMINAL_SPEED)[:, None] * (1 + CROWD_SLOWDOWN * crowd)
    success_probability = BASE_SUCCESS * np.exp(-np.maximum(0.0, crowd - CROWD_LIMIT) / CROWD_SCALE)
    success_probability *= np.where(_cleaning(building, edges, day, hour), CLEANING_SUCCESS, 1.0)
    attempts = _attempts(rng, clock, success_probability, mean_duration, attempt_interval)
    return World(
        graph,
        span=(clock.start, clock.end),
        split_time=clock.start + learn_weeks * WEEK,
        traversal=GriddedTraversal(
            clock, success_probability, mean_duration, attempts, DURATION_NOISE, FAILURE_TIMEOUT
        ),
        people=GridTable(clock, people),
        doors=Doors(GridTable(clock, doors), building.door_of_edge(edges)),
        name=f"synthetic(seed={seed}, rooms={n_rooms}, weeks={weeks})",
        timezone=timezone,
        person=SYNTHETIC_PERSON,
    )


def synthetic_door_series(
    weeks: int = 10, seed: int = 0, start: float = MONDAY_ORIGIN, timezone: str = "UTC"
) -> tuple[np.ndarray, np.ndarray]:
    """(times, states) of one generated office door, per minute over `weeks` weeks, on the
    local clock of `timezone`; 1 = open."""
    _capped(integer(weeks, "weeks", 1), "weeks", MAX_WEEKS)
    checked_timezone(timezone)
    rng = np.random.default_rng(seed)
    times = TimeGrid(start, MINUTE, weeks * WEEK // int(MINUTE)).times.copy()  # the caller's own
    day, hour = day_and_hour(times, timezone)
    schedule = _RoomSchedule(rng, 1)
    states = schedule.working(day, hour) ^ _flips(rng, 1, times.shape[0])
    return times, states[0].astype(np.float64)


def _capped(value: int, name: str, maximum: int) -> None:
    if value > maximum:
        raise ValueError(
            f"{name} must be at most {maximum}: {value!r} is over the cap (the generator's "
            "per-minute tables would not fit in memory)"
        )


def day_and_hour(times: np.ndarray, timezone: str = "UTC") -> tuple[np.ndarray, np.ndarray]:
    """Day of the week (0 = Monday) and hour of the day (float) of each time, local to
    `timezone`."""
    week_seconds = seconds_of_week(times, timezone)
    return (week_seconds // DAY).astype(np.int64), (week_seconds % DAY) / HOUR


def within(hour: np.ndarray, start: float, end: float) -> np.ndarray:
    return (hour >= start) & (hour < end)


@dataclass(frozen=True)
class _Doorway:
    """A door of the building: its `kind` ("fire", "kitchen", "meeting", "room") and, for a
    room's door, the room's index."""

    kind: str
    room: int = -1


class _Building:
    """The map: nodes with positions and kinds, edges with lengths and door rows, the loop's
    corridor segments and the special segments crowds and cleaning act on."""

    def __init__(self, n_rooms: int, rng: np.random.Generator):
        per_wing = max(2, math.ceil(n_rooms / 4) + 1)
        self.corridor = [f"Corridor{i}" for i in range(2 * per_wing)]
        self.graph = nx.DiGraph()
        self.doorways: list[_Doorway] = []
        self._door_of: dict[tuple[str, str], int] = {}
        for i, name in enumerate(self.corridor):
            south = i < per_wing
            x = CORRIDOR_SPACING * (i if south else 2 * per_wing - 1 - i)
            self.graph.add_node(name, pos=(x, 0.0 if south else WING_DISTANCE), kind="corridor")
        # The loop, in order: south wing west to east, east link, north wing east to west,
        # west link. segments[k] = (a, b) are its edges' ends.
        loop = [*self.corridor, self.corridor[0]]
        self.segments = list(itertools.pairwise(loop))
        self.east_link = (self.corridor[per_wing - 1], self.corridor[per_wing])
        self.west_link = (self.corridor[-1], self.corridor[0])
        self.wing_segments = [s for s in self.segments if s not in (self.east_link, self.west_link)]
        fire = self._door("fire")
        for a, b in self.segments:
            self._join(a, b, fire if (a, b) == self.east_link else None)
        self._rooms(n_rooms, rng)
        self._specials(per_wing)

    def _door(self, kind: str, room: int = -1) -> int:
        self.doorways.append(_Doorway(kind, room))
        return len(self.doorways) - 1

    def _join(self, a: str, b: str, door: int | None, length: float | None = None) -> None:
        if length is None:
            length = math.dist(self.graph.nodes[a]["pos"], self.graph.nodes[b]["pos"])
        for u, v in ((a, b), (b, a)):
            self.graph.add_edge(u, v, length=float(length))
            if door is not None:
                self._door_of[u, v] = door

    def _rooms(self, n_rooms: int, rng: np.random.Generator) -> None:
        depths = rng.uniform(3.0, 5.0, n_rooms)
        n_segments = len(self.wing_segments)
        for j in range(n_rooms):
            a, b = self.wing_segments[j % n_segments]
            (xa, ya), (xb, _) = self.graph.nodes[a]["pos"], self.graph.nodes[b]["pos"]
            outside = (j // n_segments) % 2 == 0
            north = ya > 0
            side = (1.0 if north else -1.0) * (1.0 if outside else -1.0)
            x, y = (xa + xb) / 2, ya + side * depths[j]
            name = f"Room{j}"
            self.graph.add_node(name, pos=(x, y), kind="lab" if outside else "office")
            if outside:
                for end in (a, b):
                    self._join(end, name, self._door("room", j))
            else:
                self._join(b, name, self._door("room", j))

    def _specials(self, per_wing: int) -> None:
        graph = self.graph
        graph.add_node(ENTRANCE, pos=(-5.0, 0.0), kind="entrance")
        self._join(self.corridor[0], ENTRANCE, None)
        kitchen_at = self.corridor[per_wing // 2]
        x = graph.nodes[kitchen_at]["pos"][0]
        graph.add_node(KITCHEN, pos=(x + 2.0, WING_DISTANCE / 2), kind="kitchen")
        self._join(kitchen_at, KITCHEN, self._door("kitchen"))
        # The lunch queue forms on the segment east of the kitchen's corridor node.
        self.kitchen_segment = next(s for s in self.segments if s[0] == kitchen_at)
        east_x = graph.nodes[self.east_link[0]]["pos"][0]
        graph.add_node(MEETING, pos=(east_x + 7.0, WING_DISTANCE / 2), kind="meeting")
        for end in self.east_link:
            self._join(end, MEETING, self._door("meeting"))
        self.entrance_segment = self.segments[0]
        north = [s for s in self.wing_segments if graph.nodes[s[0]]["pos"][1] > 0]
        self.meeting_segments = north[:2]

    def door_of_edge(self, edges: list[tuple[str, str]]) -> np.ndarray:
        return np.array([self._door_of.get(e, -1) for e in edges])

    def kinds(self, kind: str) -> np.ndarray:
        return np.array([k == kind for _, k in self.graph.nodes(data="kind")])


class _RoomSchedule:
    """Per-room weekly schedule parameters (offices and labs), as (n_rooms, 1) columns."""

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
        """(n_rooms, n_times): the occupants are in and the door is open."""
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


def meeting_times(day: np.ndarray, hour: np.ndarray) -> dict[str, np.ndarray]:
    """When the meeting room holds each of its meetings (bool per time)."""
    return {
        "all hands": (day == 0) & within(hour, 9.0, 10.0),
        "wednesday": (day == 2) & within(hour, 14.0, 15.0),
        "stand-up": (day >= 1) & (day < 5) & within(hour, 9.5, 9.75),
    }


# (day of the week, hour of the day) of each time, local: the schedules' clock.
_Clock = tuple[np.ndarray, np.ndarray]


def _door_states(
    rng: np.random.Generator, building: _Building, schedule: _RoomSchedule, when: _Clock
) -> np.ndarray:
    """Door open (bool, n_doors x n_times): the schedules, rooms' doors with random flips."""
    day, hour = when
    weekday_hours = (day < 5) & within(hour, 7.0, 19.0)
    works = ((day == 1) | (day == 3)) & within(hour, 13.5, 16.0)
    meeting = np.logical_or.reduce(list(meeting_times(day, hour).values()))
    room_states = schedule.working(day, hour)
    rows = []
    for doorway in building.doorways:
        if doorway.kind == "fire":
            rows.append(weekday_hours & ~works)
        elif doorway.kind == "kitchen":
            rows.append(weekday_hours & ~within(hour, 14.0, 14.0 + CLEANING_MINUTES / 60))
        elif doorway.kind == "meeting":
            rows.append(weekday_hours & ~meeting)
        else:
            rows.append(room_states[doorway.room])
    states = np.array(rows)
    is_room = np.array([d.kind == "room" for d in building.doorways])
    states[is_room] ^= _flips(rng, int(is_room.sum()), day.shape[0])
    return states


def _flips(rng: np.random.Generator, rows: int, n_times: int) -> np.ndarray:
    """Rare random flips of door states: about three per door and week, 5-60 min each."""
    weeks = n_times * MINUTE / WEEK
    return _intervals(rng, rows, n_times, rate=3.0 * weeks, minutes=(5, 60)) > 0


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
    rng: np.random.Generator, building: _Building, schedule: _RoomSchedule, when: _Clock
) -> np.ndarray:
    """Poisson people counts per node and minute (float, n_nodes x n_times)."""
    day, hour = when
    n_times = day.shape[0]
    weekday = np.where(day < 5, 1.0, 0.1)
    rate = np.zeros((building.graph.number_of_nodes(), n_times))
    is_room = building.kinds("lab") | building.kinds("office")
    occupants = rng.uniform(0.5, 2.5, (int(is_room.sum()), 1))
    meeting_size = rng.uniform(3.0, 6.0, (int(is_room.sum()), 1))
    rate[is_room] = 0.05 + occupants * schedule.working(day, hour)
    rate[is_room] += meeting_size * schedule.meeting(day, hour)
    corridor = building.kinds("corridor")
    busy = _bump(hour, 8.75, 0.5) + _bump(hour, 12.5, 0.4) * 1.5 + _bump(hour, 17.25, 0.5)
    daytime = 0.3 / (1 + np.exp(-(hour - 7.5) * 3)) / (1 + np.exp((hour - 19) * 3))
    corridor_scale = rng.uniform(0.5, 1.5, (int(corridor.sum()), 1))
    rate[corridor] = 0.05 + corridor_scale * (busy + daytime) * weekday
    weeks = n_times * MINUTE / WEEK
    crowd_size = rng.uniform(8.0, 15.0, int(corridor.sum()))
    rate[corridor] += _intervals(
        rng, int(corridor.sum()), n_times, 1.0 * weeks / corridor.sum(), (20, 90), crowd_size
    )
    entrance = _bump(hour, 8.75, 0.3) * 6.0 + _bump(hour, 17.25, 0.3) * 5.0 + _bump(hour, 12.0, 0.3)
    rate[building.kinds("entrance")] = 0.1 + entrance * weekday
    kitchen = (
        _bump(hour, 10.5, 0.15) * 6.0
        + _bump(hour, 15.0, 0.15) * 5.0
        + within(hour, 12.0, 13.5) * 7.0
        + within(hour, 8.0, 17.0) * 0.5
    )
    rate[building.kinds("kitchen")] = 0.05 + kitchen * weekday
    meetings = meeting_times(day, hour)
    all_hands = rng.uniform(8.0, 12.0)
    rate[building.kinds("meeting")] = (
        0.05 + meetings["all hands"] * all_hands + meetings["wednesday"] * 5.0
    ) + meetings["stand-up"] * 4.0
    return rng.poisson(rate).astype(np.float64)


def _segment_mask(edges: list[tuple[str, str]], segments) -> np.ndarray:
    """(n_edges,) True for both directions of the given corridor segments."""
    pairs = {frozenset(s) for s in segments}
    return np.array([frozenset(e) in pairs for e in edges])


def _segment_crowds(
    building: _Building, edges: list[tuple[str, str]], day: np.ndarray, hour: np.ndarray
) -> np.ndarray:
    """People in the corridor between an edge's ends at each time (n_edges x n_times)."""
    weekday = day < 5
    lunch_queue = weekday & within(hour, 12.0, 13.0)
    rush = weekday & (within(hour, 8.5, 9.25) | within(hour, 17.0, 17.5))
    waiting = (day == 0) & (
        within(hour, 8.0 + 50 / 60, 9.0 + 5 / 60) | within(hour, 10.0, 10.0 + 1 / 6)
    )
    crowd = np.zeros((len(edges), day.shape[0]))
    for segments, when, people in (
        ([building.kitchen_segment], lunch_queue, 12.0),
        ([building.entrance_segment], rush, 9.0),
        (building.meeting_segments, waiting, 10.0),
    ):
        crowd[_segment_mask(edges, segments)] += people * when
    return crowd


def _cleaning(
    building: _Building, edges: list[tuple[str, str]], day: np.ndarray, hour: np.ndarray
) -> np.ndarray:
    """Where a cleaner blocks a corridor segment (bool, n_edges x n_times)."""
    blocked = np.zeros((len(edges), day.shape[0]), dtype=bool)
    for k, segment in enumerate(building.segments):
        begin = 10.0 + k * CLEANING_MINUTES / 60
        round_ = (day < 5) & within(hour, begin, begin + CLEANING_MINUTES / 60)
        blocked[_segment_mask(edges, [segment])] |= round_
    wet_floor = (day == 4) & within(hour, 14.0, 14.75)
    blocked[_segment_mask(edges, [building.west_link])] |= wet_floor
    return blocked


def _attempts(
    rng: np.random.Generator,
    clock: TimeGrid,
    success_probability: np.ndarray,
    mean_duration: np.ndarray,
    attempt_interval: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(edge, time, duration, success) of Poisson attempts on every edge over the clock; a
    failed attempt takes the timeout."""
    n_edges = success_probability.shape[0]
    count = rng.poisson((clock.end - clock.start) / attempt_interval, n_edges)
    edges = np.repeat(np.arange(n_edges), count)
    times = rng.uniform(clock.start, clock.end, edges.shape[0])
    bins = clock.index(times)
    uniforms = rng.random((edges.shape[0], 2))
    success = uniforms[:, 0] < success_probability[edges, bins]
    noise = lognormal_factor(uniforms[:, 1], DURATION_NOISE)
    duration = np.where(success, mean_duration[edges, bins] * noise, FAILURE_TIMEOUT)
    return edges, times, duration, success
