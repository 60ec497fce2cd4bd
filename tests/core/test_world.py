"""TimeGrid, World and its processes on tiny hand-made maps; recorded worlds on the shared data."""

from __future__ import annotations

import datetime
from zoneinfo import ZoneInfo

import networkx as nx
import numpy as np
import pytest
from reference_values import WITHAM_PLACES
from tiny_maps import tiny_graph

from chronoenv.core.processes import GridTable, NominalTraversal, RecordedTraversal
from chronoenv.core.timegrid import (
    MONDAY_ORIGIN,
    TimeGrid,
    hour_of_week,
    local_day,
    seconds_of_week,
)
from chronoenv.core.world import World
from chronoenv.data import load_split
from chronoenv.data.recorded_worlds import (
    WITHAM_PLACE_NODES,
    aruba_world,
    brayford_world,
    pedestrians_world,
    witham_activity_world,
    witham_office_world,
    witham_world,
)

DAY, WEEK, HOUR, MINUTE = 86400.0, 604800.0, 3600.0, 60.0
T0 = MONDAY_ORIGIN  # a Monday 00:00 UTC
TUESDAY = T0 + DAY


# --- TimeGrid ---------------------------------------------------------------------------------


def test_timegrid_bins_by_hand():
    grid = TimeGrid(100.0, 10.0, 5)
    np.testing.assert_array_equal(grid.times, [100, 110, 120, 130, 140])
    np.testing.assert_array_equal(grid.centres, [105, 115, 125, 135, 145])
    assert grid.end == 150.0 and len(grid) == 5
    assert grid.index(100.0) == 0
    assert grid.index(109.999) == 0
    assert grid.index(110) == 1
    assert grid.index(149.9) == 4
    assert isinstance(grid.index(np.float64(120.0)), int)
    np.testing.assert_array_equal(grid.index([100.0, 125.0, 149.0]), [0, 2, 4])
    np.testing.assert_array_equal(grid.index(np.array([[100.0], [139.0]])), [[0], [3]])


def test_timegrid_times_are_built_once_and_read_only():
    grid = TimeGrid(100.0, 10.0, 3)
    assert grid.times is grid.times
    with pytest.raises(ValueError, match="read-only"):
        grid.times[0] = 0.0
    assert grid == TimeGrid(100.0, 10.0, 3) and hash(grid) == hash(TimeGrid(100.0, 10.0, 3))
    np.testing.assert_array_equal(grid.times, [100.0, 110.0, 120.0])


def test_timegrid_outside_raises_naming_the_time_or_clips():
    grid = TimeGrid(100.0, 10.0, 5)
    with pytest.raises(ValueError, match="150"):
        grid.index(150.0)
    with pytest.raises(ValueError, match=r"99\.5"):
        grid.index([120.0, 99.5])
    with pytest.raises(ValueError, match="not finite"):
        grid.index([np.nan])
    assert grid.index(99.0, clip=True) == 0
    assert grid.index(1e9, clip=True) == 4
    np.testing.assert_array_equal(grid.index([0.0, 125.0, 500.0], clip=True), [0, 2, 4])


def test_timegrid_covering():
    assert TimeGrid.covering(0.0, 95.0, 10.0) == TimeGrid(0.0, 10.0, 10)
    assert TimeGrid.covering(0.0, 100.0, 10.0) == TimeGrid(0.0, 10.0, 10)
    assert TimeGrid.covering(0.0, 100.5, 10.0).count == 11
    with pytest.raises(ValueError, match="end"):
        TimeGrid.covering(10.0, 10.0, 1.0)
    with pytest.raises(ValueError, match="step"):
        TimeGrid.covering(0.0, 10.0, 0.0)


@pytest.mark.parametrize(
    ("args", "word"),
    [
        ((0.0, 0.0, 3), "step"),
        ((0.0, -1.0, 3), "step"),
        ((0.0, 1.0, 0), "count"),
        ((0.0, 1.0, 2.5), "count"),
        ((np.nan, 1.0, 3), "start"),
    ],
)
def test_timegrid_rejects_bad_parameters(args, word):
    with pytest.raises(ValueError, match=word):
        TimeGrid(*args)


def test_time_of_week_helpers():
    assert hour_of_week(T0) == 0
    assert hour_of_week(T0 + DAY + 2.5 * HOUR) == 26
    assert hour_of_week(0.0) == 72  # 1970-01-01 was a Thursday
    assert seconds_of_week(T0 - 1.0) == WEEK - 1


@pytest.mark.parametrize("zone", ["UTC", "Asia/Tokyo", "Europe/London", "America/New_York"])
def test_local_day_is_the_calendar_day_on_the_zones_clock(zone):
    times = np.random.default_rng(0).uniform(1.6e9, 1.8e9, 500)
    epoch = datetime.date(1970, 1, 1)
    expected = [
        (datetime.datetime.fromtimestamp(t, ZoneInfo(zone)).date() - epoch).days for t in times
    ]
    assert local_day(times, zone).tolist() == expected


# --- a tiny hand-made world ---------------------------------------------------------------------


def _tiny_attempts():
    """Edge A->B: one learn attempt, act attempts on Tuesday 10:00, 10:40 and 14:05.
    Edge B->A: learn attempts only. Edge B->C: never attempted."""
    a_b = (
        np.array(
            [
                T0 + HOUR,
                TUESDAY + 10 * HOUR,
                TUESDAY + 10 * HOUR + 40 * MINUTE,
                TUESDAY + 14 * HOUR + 5 * MINUTE,
            ]
        ),
        np.array([4.0, 5.0, 9.0, 7.0]),
        np.array([True, True, False, True]),
    )
    b_a = (np.array([T0 + 100.0, T0 + 200.0]), np.array([4.0, 6.0]), np.array([True, False]))
    b_c = (np.empty(0), np.empty(0), np.empty(0, dtype=bool))
    return [a_b, b_a, b_c]


def tiny_world(window: float = 600.0, people: bool = True) -> World:
    clock = TimeGrid(T0, MINUTE, int(WEEK / MINUTE))
    minutes = np.arange(clock.count)
    table = GridTable(clock, np.vstack([minutes % 7, minutes % 2, np.zeros(clock.count)]))
    return World(
        tiny_graph(),
        span=(T0, T0 + WEEK),
        split_time=TUESDAY,
        traversal=RecordedTraversal(_tiny_attempts(), window=window),
        people=table if people else None,
        name="tiny",
    )


def first_uniform(seed: int) -> float:
    return float(np.random.default_rng(seed).random((1, 2))[0, 0])


def test_tiny_world_structure():
    world = tiny_world()
    assert world.nodes == ["A", "B", "C"]
    assert world.edges == [("A", "B"), ("B", "A"), ("B", "C")]
    assert world.index_of_edge(("B", "C")) == 2 and world.index_of_edge(1) == 1
    assert world.index_of_node("C") == 2 and world.node_index["B"] == 1
    assert world.learn_span == (T0, TUESDAY) and world.act_span == (TUESDAY, T0 + WEEK)
    assert world.length(2) == 4.0
    text = world.describe()
    assert "'tiny'" in text and "3 nodes, 3 edges" in text and "3 learn / 3 act" in text


def test_edge_samples_are_the_learn_part_only():
    world = tiny_world()
    times, durations, success = world.edge_samples(("A", "B"))
    np.testing.assert_array_equal(times, [T0 + HOUR])
    np.testing.assert_array_equal(durations, [4.0])
    np.testing.assert_array_equal(success, [True])
    assert world.edge_samples(2)[0].size == 0


def test_nearest_act_attempt_within_the_window():
    world = tiny_world()
    rng = np.random.default_rng(0)
    queries = [
        TUESDAY + 10 * HOUR + 5 * MINUTE,
        TUESDAY + 10 * HOUR + 50 * MINUTE,
        TUESDAY + 14 * HOUR,
    ]
    success, duration = world.traverse(0, queries, rng)
    np.testing.assert_array_equal(success, [True, False, True])
    np.testing.assert_array_equal(duration, [5.0, 9.0, 7.0])
    p, d = world.expected_traversal(0, queries)
    np.testing.assert_array_equal(p, [1.0, 0.0, 1.0])
    np.testing.assert_array_equal(d, [5.0, 9.0, 7.0])


def test_nearest_tie_goes_to_the_earlier_attempt():
    world = tiny_world(window=1200.0)
    success, duration = world.traverse(
        0, TUESDAY + 10 * HOUR + 20 * MINUTE, np.random.default_rng(0)
    )
    assert success and duration == 5.0


@pytest.mark.parametrize("seed", range(6))
def test_no_attempt_near_draws_from_the_same_hour_of_week(seed):
    # 10:20 is 20 min from both Tuesday-10h attempts: a draw between the two, by time order.
    world = tiny_world()
    query = TUESDAY + 10 * HOUR + 20 * MINUTE
    success, duration = world.traverse(0, query, np.random.default_rng(seed))
    expected = (True, 5.0) if first_uniform(seed) < 0.5 else (False, 9.0)
    assert (bool(success), float(duration)) == expected
    p, d = world.expected_traversal(0, query)
    assert p == pytest.approx(0.5) and d == pytest.approx(7.0)


@pytest.mark.parametrize("seed", range(6))
def test_empty_hour_draws_from_all_act_attempts(seed):
    world = tiny_world()
    query = TUESDAY + DAY + 3 * HOUR  # Wednesday 03:00: no attempt in that hour of the week
    success, duration = world.traverse(0, query, np.random.default_rng(seed))
    act = [(True, 5.0), (False, 9.0), (True, 7.0)]
    assert (bool(success), float(duration)) == act[int(first_uniform(seed) * 3)]
    p, d = world.expected_traversal(0, query)
    assert p == pytest.approx(2 / 3) and d == pytest.approx(7.0)


def test_replays_after_the_first_answer_alike_from_the_hour_groups_built_once():
    world = tiny_world()
    query = np.array([TUESDAY + DAY + 3 * HOUR, TUESDAY + 10 * HOUR + 20 * MINUTE])
    edges = np.zeros(2, dtype=np.int64)
    first = world.traversal.expected(edges, query, world.split_time)
    (built,) = world.traversal._hour_groups_of.values()
    again = world.traversal.expected(edges, query, world.split_time)
    world.traversal.outcome(edges, query, np.full((2, 2), 0.5), world.split_time)
    assert list(world.traversal._hour_groups_of.values()) == [built]
    np.testing.assert_array_equal(first, again)
    np.testing.assert_allclose(first, [[2 / 3, 0.5], [7.0, 7.0]])


def test_world_refuses_a_traversal_on_another_clock():
    with pytest.raises(ValueError, match=r"'Europe/London'.*timezone is 'UTC'"):
        World(
            tiny_graph(),
            span=(T0, T0 + WEEK),
            split_time=TUESDAY,
            traversal=RecordedTraversal(_tiny_attempts(), timezone="Europe/London"),
        )


@pytest.mark.parametrize("seed", range(4))
def test_edge_without_act_attempts_draws_from_its_learn_attempts(seed):
    world = tiny_world()
    success, duration = world.traverse(1, TUESDAY + 5 * HOUR, np.random.default_rng(seed))
    learn = [(True, 4.0), (False, 6.0)]
    assert (bool(success), float(duration)) == learn[int(first_uniform(seed) * 2)]
    p, d = world.expected_traversal(1, TUESDAY + 5 * HOUR)
    assert p == pytest.approx(0.5) and d == pytest.approx(5.0)


def test_never_attempted_edge_without_a_stand_in_takes_the_pooled_rate():
    world = tiny_world()
    # Pooled over the six recorded attempts: 4 successes (durations 4, 5, 7, 4: median 4.5),
    # 2 failures (9 and 6: median 7.5).
    u = [first_uniform(seed) for seed in (1, 2)]
    for seed, uniform in zip((1, 2), u, strict=True):
        success, duration = world.traverse(2, TUESDAY, np.random.default_rng(seed))
        assert bool(success) == (uniform < 4 / 6)
        assert float(duration) == (4.5 if uniform < 4 / 6 else 7.5)
    p, d = world.expected_traversal(2, TUESDAY)
    assert p == pytest.approx(4 / 6) and d == pytest.approx(4 / 6 * 4.5 + 2 / 6 * 7.5)


def test_never_attempted_edge_replays_its_stand_in():
    a_b, _, empty = _tiny_attempts()
    traversal = RecordedTraversal([a_b, empty], stand_in=[1, 0])
    np.testing.assert_array_equal(traversal.source, [0, 0])
    times = np.array([TUESDAY + 10 * HOUR, TUESDAY + 12 * HOUR, T0 + 4 * DAY])
    uniforms = np.random.default_rng(3).random((3, 2))
    for method, args in (("outcome", (times, uniforms, TUESDAY)), ("expected", (times, TUESDAY))):
        own = getattr(traversal, method)(np.zeros(3, dtype=np.int64), *args)
        borrowed = getattr(traversal, method)(np.ones(3, dtype=np.int64), *args)
        for x, y in zip(own, borrowed, strict=True):
            np.testing.assert_array_equal(x, y)
    # A stand-in without attempts of its own lends nothing: the pooled rule.
    assert RecordedTraversal([empty, a_b], stand_in=[-1, 0]).source.tolist() == [-1, 1]
    with pytest.raises(ValueError, match="stand_in"):
        RecordedTraversal([a_b, empty], stand_in=[1, 2])


def test_traverse_is_reproducible_and_equals_one_query_at_a_time():
    world = tiny_world()
    rng = np.random.default_rng(42)
    edges = rng.integers(0, 3, 300)
    times = rng.uniform(TUESDAY, T0 + WEEK, 300)
    batch = world.traverse(edges, times, np.random.default_rng(7))
    again = world.traverse(edges, times, np.random.default_rng(7))
    one_rng = np.random.default_rng(7)
    singles = [world.traverse(int(e), float(t), one_rng) for e, t in zip(edges, times, strict=True)]
    for k in range(2):
        np.testing.assert_array_equal(batch[k], again[k])
        np.testing.assert_array_equal(batch[k], [single[k] for single in singles])
    assert batch[0].shape == (300,) and batch[0].dtype == bool


def test_traverse_broadcasts_edges_against_times():
    world = tiny_world()
    times = np.array([[TUESDAY + 10 * HOUR], [TUESDAY + 14 * HOUR + 5 * MINUTE]])
    success, duration = world.traverse(np.array([0, 1]), times, np.random.default_rng(0))
    assert success.shape == (2, 2)
    # Edge 0 replays the attempts at those times; edge 1 draws from its learn attempts.
    np.testing.assert_array_equal(duration[:, 0], [5.0, 7.0])
    assert set(duration[:, 1]) <= {4.0, 6.0}


def test_people_truth_and_learn_samples():
    world = tiny_world()
    minute = 2000  # in the act part (after 1440 minutes)
    t = T0 + minute * MINUTE + 30.0
    np.testing.assert_array_equal(world.people([0, 1, 2], t), [minute % 7, minute % 2, 0])
    times, values = world.people_samples("A")
    np.testing.assert_array_equal(times, T0 + MINUTE * np.arange(1440))
    np.testing.assert_array_equal(values, np.arange(1440) % 7)
    with pytest.raises(ValueError, match="no people process"):
        tiny_world(people=False).people(0, t)


# --- doors --------------------------------------------------------------------------------------


def _tuesday_nine_door(start: float, weeks: int = 2):
    """A door per minute from `start`, open only on Tuesdays 09:00-10:00."""
    times = start + MINUTE * np.arange(int(weeks * WEEK / MINUTE))
    week_seconds = seconds_of_week(times)
    is_tuesday_nine = (week_seconds >= DAY + 9 * HOUR) & (week_seconds < DAY + 10 * HOUR)
    return times, is_tuesday_nine.astype(float)


def test_bind_door_keeps_time_of_week_and_closes_the_edge():
    world = tiny_world()
    # A series from a Wednesday, 100 weeks before the world: shifted by whole weeks.
    world.bind_door(("A", "B"), _tuesday_nine_door(T0 - 100 * WEEK + 2 * DAY))
    assert world.door_edges == [0, 1]  # both directions of the doorway
    times = [TUESDAY + 9.5 * HOUR, TUESDAY + 10.5 * HOUR, TUESDAY + 8.99 * HOUR]
    np.testing.assert_array_equal(world.door_open(0, times), [True, False, False])
    np.testing.assert_array_equal(world.door_open(1, times), [True, False, False])
    np.testing.assert_array_equal(world.door_open(2, times), [True, True, True])
    # Tuesday 10:05 is next to a successful attempt, but the door is closed then.
    success, _ = world.traverse(0, TUESDAY + 10 * HOUR + 5 * MINUTE, np.random.default_rng(0))
    assert not success
    assert world.expected_traversal(0, TUESDAY + 10 * HOUR + 5 * MINUTE)[0] == 0.0
    # The learn attempt on Monday 01:00 happened with the door closed: a failure to learn from.
    np.testing.assert_array_equal(world.edge_samples(0)[2], [False])


def test_bind_door_one_direction_only():
    world = tiny_world()
    world.bind_door(0, _tuesday_nine_door(T0), both_directions=False)
    assert world.door_edges == [0]


def test_bind_door_fills_gaps_from_the_same_time_of_week():
    world = tiny_world()
    times, states = _tuesday_nine_door(T0 - 5 * DAY)  # its first Tuesday is the world's Tuesday
    keep = (times < TUESDAY) | (times >= TUESDAY + DAY)
    world.bind_door(0, (times[keep], states[keep]))
    np.testing.assert_array_equal(
        world.door_open(0, [TUESDAY + 9.5 * HOUR, TUESDAY + 11 * HOUR]), [True, False]
    )


def test_bind_door_needs_every_time_of_week():
    world = tiny_world()
    times, states = _tuesday_nine_door(T0 + 2 * DAY, weeks=1)
    with pytest.raises(ValueError, match="time of week"):
        world.bind_door(0, (times[:1440], states[:1440]))  # one Wednesday only


def test_bind_door_rejects_bad_series():
    world = tiny_world()
    with pytest.raises(ValueError, match="0 \\(closed\\) or 1"):
        world.bind_door(0, (np.array([T0, T0 + 60]), np.array([0.0, 0.5])))
    with pytest.raises(ValueError, match="increasing"):
        world.bind_door(0, (np.array([T0 + 60, T0]), np.array([0.0, 1.0])))
    with pytest.raises(ValueError, match="unknown edge"):
        world.bind_door(("A", "C"), _tuesday_nine_door(T0))


# --- bad input ---------------------------------------------------------------------------------


def test_unknown_elements_raise():
    world = tiny_world()
    with pytest.raises(ValueError, match="unknown edge \\('C', 'A'\\)"):
        world.index_of_edge(("C", "A"))
    with pytest.raises(ValueError, match="unknown node 'Z'"):
        world.people_samples("Z")
    with pytest.raises(ValueError, match="unknown edge 7"):
        world.edge_samples(7)
    with pytest.raises(ValueError, match="edges holds index 3"):
        world.traverse([0, 3], TUESDAY, np.random.default_rng(0))
    with pytest.raises(ValueError, match="edges holds index -1"):
        world.door_open(-1, TUESDAY)
    with pytest.raises(ValueError, match="integer indices"):
        world.expected_traversal(np.array([0.5]), TUESDAY)
    with pytest.raises(ValueError, match="nodes holds index 5"):
        world.people(5, TUESDAY)


def test_times_outside_the_act_part_raise():
    world = tiny_world()
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=f"time {T0 + HOUR!r} lies outside the act part"):
        world.traverse(0, T0 + HOUR, rng)
    with pytest.raises(ValueError, match="outside the act part"):
        world.people(0, [TUESDAY, T0 + WEEK])
    with pytest.raises(ValueError, match="outside the act part"):
        world.door_open(0, T0 + 2 * WEEK)
    with pytest.raises(TypeError, match="Generator"):
        world.traverse(0, TUESDAY, 3)


def test_bad_world_construction_raises():
    traversal = NominalTraversal([1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="empty map"):
        World(nx.DiGraph(), (0.0, 10.0), 5.0, NominalTraversal([1.0]))
    no_pos = tiny_graph()
    del no_pos.nodes["B"]["pos"]
    with pytest.raises(ValueError, match="node 'B' has no 'pos'"):
        World(no_pos, (0.0, 10.0), 5.0, traversal)
    with pytest.raises(ValueError, match="split_time"):
        World(tiny_graph(), (0.0, 10.0), 10.0, traversal)
    with pytest.raises(ValueError, match="span"):
        World(tiny_graph(), (10.0, 0.0), 5.0, traversal)
    with pytest.raises(ValueError, match="covers 1 edges but the graph has 3"):
        World(tiny_graph(), (0.0, 10.0), 5.0, NominalTraversal([1.0]))
    short = GridTable(TimeGrid(0.0, 1.0, 5), np.zeros((3, 5)))
    with pytest.raises(ValueError, match="people covers"):
        World(tiny_graph(), (0.0, 10.0), 5.0, traversal, people=short)
    with pytest.raises(ValueError, match="not sorted"):
        RecordedTraversal([(np.array([2.0, 1.0]), np.ones(2), np.ones(2, dtype=bool))])


def test_nominal_traversal_always_succeeds():
    world = World(tiny_graph(), (0.0, 100.0), 50.0, NominalTraversal([6.0, 6.0, 8.0]))
    success, duration = world.traverse([0, 2], [60.0, 99.0], np.random.default_rng(0))
    np.testing.assert_array_equal(success, [True, True])
    np.testing.assert_array_equal(duration, [6.0, 8.0])


# --- recorded worlds on the shared data ----------------------------------------------------------


@pytest.fixture(scope="module")
def witham(datasets):
    return witham_world(datasets)


def test_witham_world_map_and_attempts(witham):
    assert len(witham.edges) == 62
    assert len(witham.nodes) == 18
    learn = sum(witham.edge_samples(e)[0].size for e in range(62))
    act = sum(witham.traversal.samples(e, *witham.act_span)[0].size for e in range(62))
    assert learn + act == 30625
    assert 0.4 < learn / 30625 < 0.6  # the default split halves the attempts
    lab_door = witham.index_of_edge(("LabDoor1", "LabDoor2"))
    assert witham.length(lab_door) == pytest.approx(3.0)
    assert witham.length(witham.index_of_edge(("WayPoint2", "Printer"))) is None
    assert all(len(witham.graph.nodes[n]["pos"]) == 2 for n in witham.nodes)
    assert not witham.has_people


def test_witham_replays_a_recorded_act_attempt(witham, datasets):
    rows = np.loadtxt(datasets / "witham_wharf_edges" / "LabDoor1_LabDoor2.data")
    act = rows[rows[:, 0] >= witham.split_time]
    row = act[len(act) // 2]
    e = witham.index_of_edge(("LabDoor1", "LabDoor2"))
    success, duration = witham.traverse(e, row[0], np.random.default_rng(0))
    same_time = act[act[:, 0] == row[0]][0]  # the first of any attempts at that second
    assert bool(success) == bool(same_time[2]) and duration == same_time[1]


def test_witham_world_custom_split(datasets):
    world = witham_world(datasets, split=0.25)
    assert world.split_time == pytest.approx(world.span[0] + 0.25 * (world.span[1] - world.span[0]))
    with pytest.raises(ValueError, match="split"):
        witham_world(datasets, split=5.0)


def test_witham_edges_without_attempts_replay_their_reverse_edge(witham):
    traversal = witham.traversal
    for e, (u, v) in enumerate(witham.edges):
        if traversal.samples(e, *witham.span)[0].size == 0:
            reverse = witham.edge_index.get((v, u), -1)
            has_reverse = reverse >= 0 and traversal.samples(reverse, *witham.span)[0].size > 0
            assert traversal.source[e] == (reverse if has_reverse else -1)
        else:
            assert traversal.source[e] == e
    p, _ = witham.expected_traversal(np.arange(len(witham.edges)), witham.split_time)
    assert (p > 0).any() and np.isfinite(p).all()


def test_witham_office_puts_the_recorded_person_on_the_map(datasets, witham):
    office = witham_office_world(datasets)
    assert office.nodes == witham.nodes and office.split_time == witham.split_time
    people = office.people_table.values
    assert set(np.unique(people)) <= {0.0, 1.0} and people.sum(axis=0).max() == 1.0
    mapped = {office.node_index[n] for n in WITHAM_PLACE_NODES.values()}
    assert set(np.flatnonzero(people.sum(axis=1))) <= mapped
    # Minute by minute of the week: the learn part repeats the log's first week, the act
    # part its second, so the two parts differ.
    minutes = office.clock.times
    learn = minutes < office.split_time
    week_minute = (seconds_of_week(minutes) // 60).astype(int)
    first_learn = np.flatnonzero(learn)[np.argmax(week_minute[learn] == 600)]
    later_learn = first_learn + 10080
    np.testing.assert_array_equal(people[:, first_learn], people[:, later_learn])
    act_profile = people[:, ~learn][:, : 7 * 1440].sum()
    assert act_profile > 0 and not np.array_equal(
        people[:, learn][:, :10080], people[:, ~learn][:, :10080]
    )


def test_presence_worlds_place_names(datasets):
    office = witham_activity_world(datasets)
    assert office.nodes == WITHAM_PLACES
    assert office.span == (MONDAY_ORIGIN, MONDAY_ORIGIN + 14 * DAY)
    times = np.arange(office.split_time, office.span[1], 997.0)
    occupied = office.people(np.arange(8)[:, None], times[None, :])
    np.testing.assert_array_equal(occupied.sum(axis=0), 1.0)  # one person, one place
    assert len(office.edges) == 8 * 7
    aruba = aruba_world(datasets)
    assert {"Kitchen", "Living_Room", "Master_Bedroom", "Office"} <= set(aruba.nodes)
    assert aruba.span[1] - aruba.span[0] == 120960 * MINUTE
    brayford = brayford_world(datasets)
    assert brayford.nodes == [f"presence_{i}" for i in range(8)]
    assert brayford.span[1] - brayford.span[0] == 1008 * 600.0
    values = brayford.people_samples(0)[1]
    assert set(np.unique(values)) <= {0.0, 1.0}


def test_pedestrians_world_counts_every_detection(datasets):
    world = pedestrians_world(datasets)
    assert world.nodes == ["Junction", "WestArm", "EastArm", "NorthArm"]
    assert world.split_time == 1496880000.0  # midnight between the two days
    learn = sum(world.people_samples(n)[1].sum() for n in range(4))
    act = world.people_table.values[:, world.people_table.grid.index(world.split_time) :].sum()
    assert learn + act == 87749
    assert learn > 0 and act > 0


def test_greg_door_bound_to_witham_keeps_its_weekly_profile(datasets):
    train = load_split(datasets / "greg_door_2016_min").train
    world = witham_world(datasets)  # a fresh one: binding changes the world
    world.bind_door(("LabDoor1", "LabDoor2"), train)
    assert world.door_edges == sorted(
        [
            world.index_of_edge(("LabDoor1", "LabDoor2")),
            world.index_of_edge(("LabDoor2", "LabDoor1")),
        ]
    )
    states = world.doors.table.values[0]

    def open_per_hour_of_week(times, values):
        hours = hour_of_week(times)
        return np.bincount(hours, values, 168) / np.bincount(hours, minlength=168)

    bound = open_per_hour_of_week(world.clock.times, states)
    recorded = open_per_hour_of_week(train.times, train.values)
    assert np.corrcoef(bound, recorded)[0, 1] > 0.95
    assert states.mean() == pytest.approx(train.values.mean(), abs=0.01)


def test_grid_table_at_is_the_bin_holding_the_time():
    # rows: minute % 7, minute % 2, zeros; the bin of t is floor((t - T0) / 60)
    table = tiny_world().people_table
    assert table is not None
    queries = [(0, 0.0), (0, 59.999), (0, 60.0), (1, 61.5), (0, 7 * 60.0 + 1.0), (2, 90.0)]
    rows = np.array([row for row, _ in queries])
    seconds = np.array([s for _, s in queries])
    expected = [[int(s // 60) % 7, int(s // 60) % 2, 0][row] for row, s in queries]
    np.testing.assert_array_equal(table.at(rows, T0 + seconds), expected)
    with pytest.raises(ValueError, match="outside"):
        table.at(np.array([0]), np.array([T0 - 1.0]))


def test_people_samples_are_the_callers_own_arrays():
    world = tiny_world()
    times, values = world.people_samples("A")
    times[:] = -1.0
    values[:] = -1.0
    again_times, again_values = world.people_samples("A")
    assert (again_times != -1.0).all() and (again_values != -1.0).all()
