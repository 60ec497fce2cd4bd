"""The synthetic office generator: determinism, structure, rhythms, speed."""

from __future__ import annotations

import time

import numpy as np
import pytest

from chronoenv.data.synthetic import default_world, synthetic_door_series, synthetic_world
from chronoenv.timegrid import MONDAY_ORIGIN, seconds_of_week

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
    corridor = [f"Corridor{i}" for i in range(4)]
    rooms = [f"Room{j}" for j in range(8)]
    assert world.nodes == corridor + rooms
    assert len(world.edges) == 2 * 3 + 2 * 8
    assert world.span == (MONDAY_ORIGIN, MONDAY_ORIGIN + 3 * WEEK)
    assert world.split_time == MONDAY_ORIGIN + 2 * WEEK
    assert world.people_table.values.shape == (12, 3 * 10080)
    # Each room has one door, shared by its two edges; corridor edges have none.
    rows = world.doors.of_edge
    for j, room in enumerate(rooms):
        corridor_node = corridor[j // 2]
        into, out = world.edge_index[(corridor_node, room)], world.edge_index[(room, corridor_node)]
        assert rows[into] == rows[out] >= 0
    assert sorted(world.door_edges) == sorted(
        world.edge_index[e] for e in world.edges if "Room" in e[0] + e[1]
    )
    for u, v in world.edges:
        assert world.graph.edges[u, v]["length"] > 0
    for j in range(8):  # rooms alternate above and below the spine, at their corridor node
        x, y = world.graph.nodes[f"Room{j}"]["pos"]
        assert x == world.graph.nodes[corridor[j // 2]]["pos"][0] and (y > 0) == (j % 2 == 0)


def test_other_sizes():
    small = synthetic_world(n_rooms=5, weeks=2, learn_weeks=1)
    assert len(small.nodes) == 3 + 5 and len(small.edges) == 2 * 2 + 2 * 5
    assert small.act_span == (MONDAY_ORIGIN + WEEK, MONDAY_ORIGIN + 2 * WEEK)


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
    corridors = [world.node_index[f"Corridor{i}"] for i in range(4)]
    for c in corridors:
        assert people[c, noon].mean() > 3 * people[c, night].mean()
    rooms = [world.node_index[f"Room{j}"] for j in range(8)]
    office_hours = weekday & (hour >= 10) & (hour < 11)
    sunday_hours = sunday & (hour >= 10) & (hour < 11)
    assert people[rooms][:, office_hours].mean() > 3 * people[rooms][:, sunday_hours].mean()


def test_doors_open_in_office_hours_and_differ(world):
    doors = world.doors.table.values
    hour, day = _hour_and_day(world.clock.times)
    weekday = day < 5
    morning = weekday & (hour >= 10) & (hour < 11)
    night = weekday & (hour >= 2) & (hour < 3)
    assert doors[:, morning].mean() > 0.7
    assert doors[:, night].mean() < 0.1
    assert doors[:, day == 6].mean() < 0.1
    assert len({row.tobytes() for row in doors}) == doors.shape[0]  # no two doors alike


def test_traversal_slows_and_fails_with_crowds(world):
    e = world.edge_index[("Corridor0", "Corridor1")]
    people = world.people_table.values
    crowd = people[world.node_index["Corridor0"]] + people[world.node_index["Corridor1"]]
    p = world.traversal.success_probability.values[e]
    duration = world.traversal.mean_duration.values[e]
    assert p[crowd == 0].min() > p[crowd >= 12].max()
    assert duration[crowd == 0].max() < duration[crowd >= 5].min()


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
    t = world.split_time + 3 * DAY + 10 * HOUR  # a Thursday morning, no door on this edge
    p, mean_duration = world.expected_traversal(e, t)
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
    assert 0.8 < success.mean() < 1.0  # a corridor edge: no door, rare crowds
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
    ],
)
def test_bad_parameters_raise(kwargs, word):
    with pytest.raises(ValueError, match=word):
        synthetic_world(**kwargs)
