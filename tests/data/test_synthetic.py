"""The synthetic office generator: determinism, structure, route choice, rhythms, speed."""

from __future__ import annotations

import time

import networkx as nx
import numpy as np
import pytest

from chronoenv.core.timegrid import MONDAY_ORIGIN, seconds_of_week
from chronoenv.data.synthetic import (
    FAILURE_TIMEOUT,
    default_world,
    synthetic_door_series,
    synthetic_world,
)

DAY, WEEK, HOUR, MINUTE = 86400.0, 604800.0, 3600.0, 60.0


@pytest.fixture(scope="module")
def world():
    return default_world()


def _hour_and_day(times):
    week_seconds = seconds_of_week(times)
    return (week_seconds % DAY) / HOUR, week_seconds // DAY


def test_same_seed_same_world_other_seed_other_world():
    a, b, c = synthetic_world(seed=3), synthetic_world(seed=3), synthetic_world(seed=4)
    np.testing.assert_array_equal(a.people_table.values, b.people_table.values)
    np.testing.assert_array_equal(a.doors.table.values, b.doors.table.values)
    np.testing.assert_array_equal(
        a.traversal.success_probability.values, b.traversal.success_probability.values
    )
    for e in range(len(a.edges)):
        for x, y in zip(a.edge_samples(e), b.edge_samples(e), strict=True):
            np.testing.assert_array_equal(x, y)
    assert a.nodes == c.nodes
    assert not np.array_equal(a.people_table.values, c.people_table.values)


def test_default_structure_and_sizes(world):
    corridor = [f"Corridor{i}" for i in range(6)]
    rooms = [f"Room{j}" for j in range(8)]
    assert world.nodes == [*corridor, *rooms, "Entrance", "Kitchen", "Meeting"]
    # loop 6, labs 4 x 2 doors, offices 4, entrance, kitchen, meeting 2 doors; both ways
    assert len(world.edges) == 2 * (6 + 4 * 2 + 4 + 1 + 1 + 2)
    assert world.span == (MONDAY_ORIGIN, MONDAY_ORIGIN + 3 * WEEK)
    assert world.split_time == MONDAY_ORIGIN + 2 * WEEK
    assert world.people_table.values.shape == (17, 3 * 10080)
    rows = world.doors.of_edge
    for u, v in world.edges:  # the two directions of a doorway share its door
        assert rows[world.edge_index[u, v]] == rows[world.edge_index[v, u]]
        assert world.graph.edges[u, v]["length"] > 0
    labs = [r for r in rooms if world.graph.nodes[r]["kind"] == "lab"]
    assert labs == rooms[:4]
    for lab in labs:  # two doors, each its own
        doors = {rows[world.edge_index[lab, c]] for c in world.graph.successors(lab)}
        assert len(doors) == 2 and min(doors) >= 0
    fire = rows[world.edge_index["Corridor2", "Corridor3"]]
    assert fire >= 0 and rows[world.edge_index["Corridor5", "Corridor0"]] == -1


def test_the_map_has_alternative_routes(world):
    graph = world.graph
    # The loop: two edge-disjoint ways between the wings, and around every corridor segment.
    assert nx.edge_connectivity(graph, "Corridor0", "Corridor3") >= 2
    for u, v in [
        ("Corridor0", "Corridor1"),
        ("Corridor1", "Corridor2"),
        ("Corridor2", "Corridor3"),
    ]:
        detour = graph.copy()
        detour.remove_edges_from([(u, v), (v, u)])
        assert nx.has_path(detour, u, v)
    # A lab is a bypass of its segment; the meeting room of the fire door.
    assert set(graph.successors("Room0")) == {"Corridor0", "Corridor1"}
    assert set(graph.successors("Meeting")) == {"Corridor2", "Corridor3"}


def test_other_sizes():
    small = synthetic_world(n_rooms=5, weeks=2, learn_weeks=1)
    assert [n for n in small.nodes if n.startswith("Corridor")] == [
        f"Corridor{i}" for i in range(6)
    ]
    assert small.act_span == (MONDAY_ORIGIN + WEEK, MONDAY_ORIGIN + 2 * WEEK)
    one = synthetic_world(n_rooms=1, weeks=2, learn_weeks=1)
    assert len(one.nodes) == 4 + 1 + 3 and nx.is_strongly_connected(one.graph)


def test_builds_fast():
    synthetic_world(seed=11)  # warm caches
    started = time.perf_counter()
    synthetic_world(seed=12)
    assert time.perf_counter() - started < 1.0


def test_people_follow_daily_and_weekly_rhythms(world):
    people = world.people_table.values
    hour, day = _hour_and_day(world.people_table.grid.times)
    weekday, sunday = day < 5, day == 6
    noon = weekday & (hour >= 12) & (hour < 13)
    night = weekday & (hour >= 3) & (hour < 4)
    assert people[:, noon].mean() > 5 * people[:, night].mean()
    rooms = [world.node_index[f"Room{j}"] for j in range(8)]
    office_hours = weekday & (hour >= 10) & (hour < 11)
    sunday_hours = sunday & (hour >= 10) & (hour < 11)
    assert people[rooms][:, office_hours].mean() > 3 * people[rooms][:, sunday_hours].mean()
    # The busiest place moves through the day: entrance at arrival, kitchen at lunch, the
    # meeting room during Monday's all hands only.
    arrival = weekday & (hour >= 8.6) & (hour < 8.9)
    busiest = {world.nodes[int(np.argmax(people[:, when].mean(axis=1)))] for when in (arrival,)}
    assert busiest == {"Entrance"}
    assert world.nodes[int(np.argmax(people[:, noon].mean(axis=1)))] == "Kitchen"
    meeting = world.node_index["Meeting"]
    all_hands = (day == 0) & (hour >= 9) & (hour < 10)
    tuesday = (day == 1) & (hour >= 9) & (hour < 9.5)
    assert people[meeting, all_hands].mean() > 7 > 10 * people[meeting, tuesday].mean()


def test_doors_follow_their_schedules(world):
    doors = world.doors.table.values
    hour, day = _hour_and_day(world.clock.times)
    weekday = day < 5
    morning = weekday & (hour >= 10) & (hour < 11)
    night = weekday & (hour >= 2) & (hour < 3)
    rooms = [
        world.doors.of_edge[world.edge_index[a, b]] for a, b in world.edges if a.startswith("Room")
    ]
    assert doors[rooms][:, morning].mean() > 0.7
    assert doors[:, night].mean() < 0.1
    assert doors[:, day == 6].mean() < 0.1
    fire = doors[world.doors.of_edge[world.edge_index["Corridor2", "Corridor3"]]]
    works = (hour >= 13.5) & (hour < 16)
    assert not fire[((day == 1) | (day == 3)) & works].any()
    assert fire[((day == 0) | (day == 2) | (day == 4)) & works].all()


def test_crowds_and_cleaning_block_specific_segments_at_specific_hours(world):
    p = world.traversal.success_probability.values
    hour, day = _hour_and_day(world.clock.times)
    weekday = day < 5
    queue = world.edge_index["Corridor1", "Corridor2"]  # east of the kitchen
    other = world.edge_index["Corridor4", "Corridor5"]
    lunch = weekday & (hour >= 12.1) & (hour < 12.9)
    assert p[queue, lunch].mean() < 0.3 < 0.8 < p[other, lunch].mean()
    cleaned = weekday & (hour >= 10) & (hour < 10 + 1 / 6)  # the first segment of the round
    first = world.edge_index["Corridor0", "Corridor1"]
    assert (
        p[first, cleaned].max()
        <= 0.05
        < 0.8
        < p[first, weekday & (hour >= 11) & (hour < 11.5)].mean()
    )
    west = world.edge_index["Corridor5", "Corridor0"]
    assert p[west, (day == 4) & (hour >= 14) & (hour < 14.75)].max() <= 0.05
    assert p[west, (day == 3) & (hour >= 14) & (hour < 14.75)].min() > 0.5


def test_traversal_slows_and_fails_with_crowds(world):
    e = world.edge_index[("Corridor5", "Corridor0")]  # the west link: no door
    people = world.people_table.values
    crowd = people[world.node_index["Corridor5"]] + people[world.node_index["Corridor0"]]
    hour, day = _hour_and_day(world.clock.times)
    not_cleaned = ~((hour >= 10) & (hour < 11.5)) & ~(day == 4)
    p = world.traversal.success_probability.values[e]
    duration = world.traversal.mean_duration.values[e]
    assert p[not_cleaned & (crowd == 0)].min() > p[not_cleaned & (crowd >= 12)].max()
    assert duration[crowd == 0].max() < duration[crowd >= 5].min()


def test_a_failed_attempt_costs_the_timeout(world):
    e = world.edge_index["Corridor2", "Corridor3"]  # the fire door, closed at night
    night = world.split_time + 2 * HOUR
    success, duration = world.traverse(np.full(5, e), night, np.random.default_rng(0))
    assert not success.any() and (duration == FAILURE_TIMEOUT).all()
    p, mean = world.expected_traversal(e, night)
    assert p == 0 and mean == FAILURE_TIMEOUT
    _, durations, succeeded = world.edge_samples(e)
    assert (durations[~succeeded] == FAILURE_TIMEOUT).all()
    assert (durations[succeeded] < FAILURE_TIMEOUT).all()


def test_closed_door_fails_and_open_door_mostly_succeeds(world):
    e = world.edge_index[("Corridor0", "Room0")]
    times = np.arange(world.split_time, world.span[1], 7 * MINUTE)
    open_ = world.door_open(e, times)
    success, duration = world.traverse(e, times, np.random.default_rng(0))
    assert not success[~open_].any()
    assert success[open_].mean() > 0.8
    assert (duration > 0).all()


def test_traverse_matches_the_tables_on_average(world):
    e = world.edge_index[("Corridor1", "Corridor2")]
    t = world.split_time + 3 * DAY + 10.5 * HOUR  # a Thursday morning, no door on this edge
    p, mean_duration = world.expected_traversal(e, t)
    assert 0.5 < p < 1
    success, duration = world.traverse(np.full(40000, e), t, np.random.default_rng(5))
    assert abs(success.mean() - p) < 4 * np.sqrt(p * (1 - p) / 40000) + 1e-9
    assert duration.mean() == pytest.approx(mean_duration, rel=0.005)
    one_rng = np.random.default_rng(5)
    singles = [world.traverse(e, t, one_rng) for _ in range(20)]
    np.testing.assert_array_equal(duration[:20], [d for _, d in singles])


def test_learn_samples_are_attempts_in_the_learn_part(world):
    times, durations, success = world.edge_samples(0)
    assert times.size > 500  # every 15 minutes over two weeks on average: ~1344
    assert times.min() >= world.span[0] and times.max() < world.split_time
    assert (np.diff(times) >= 0).all() and (durations > 0).all()
    assert 0.8 < success.mean() < 1.0  # a corridor edge: no door, crowds some hours
    node_times, values = world.people_samples("Corridor0")
    assert node_times.size == 2 * 10080 and (values >= 0).all()


def test_synthetic_door_series():
    times, states = synthetic_door_series(weeks=2, seed=1)
    assert times.shape == states.shape == (2 * 10080,)
    assert times[0] == MONDAY_ORIGIN and (np.diff(times) == MINUTE).all()
    assert set(np.unique(states)) <= {0.0, 1.0}
    again = synthetic_door_series(weeks=2, seed=1)[1]
    np.testing.assert_array_equal(states, again)
    hour, day = _hour_and_day(times)
    assert states[(day < 5) & (hour >= 10) & (hour < 11)].mean() > 0.5
    assert states[(hour >= 1) & (hour < 4)].mean() < 0.2


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"n_rooms": 0}, "n_rooms"),
        ({"weeks": 1}, "weeks"),
        ({"learn_weeks": 3}, "learn_weeks"),
        ({"attempt_interval": 0.0}, "attempt_interval"),
        ({"weeks": 10**6}, "at most 52"),
        ({"n_rooms": 10**4}, "at most 40"),
        ({"attempt_interval": 1e-3}, "at least 60"),
    ],
)
def test_bad_parameters_raise(kwargs, word):
    with pytest.raises(ValueError, match=word):
        synthetic_world(**kwargs)
