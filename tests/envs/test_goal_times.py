"""The time-to-goal tables of TopoNav against one plain search per action."""

from __future__ import annotations

import numpy as np
import pytest

from chronoenv.envs import goal_times as goal_times_module
from chronoenv.envs.goal_times import (
    DELAY_HALF,
    TOLERANCE,
    GoalProfile,
    GoalTimes,
    goal_profile,
    profile_of,
)
from chronoenv.envs.topo_nav import TopoNavEnv
from planners.td_dijkstra import NO_GOAL, arrivals_of_values

# Doors closed for hours at a time, so many planned routes wait before they leave.
CONFIG = {"world_options": {"n_rooms": 4, "weeks": 2, "learn_weeks": 1}, "predictor": "hist"}


def searched_seconds(plan, u, t, g):
    """(node seconds, seconds per action) to goal g from u at t, by the definition: one
    search from u at t; per slot, leave now, then a search from its target; for the wait
    action, a search from u after the wait."""
    graph = plan.graph
    n_nodes = graph.indptr.shape[0] - 1

    def arrive(source, start):
        if source == g:
            return start
        arrival, via = np.empty(n_nodes), np.empty(n_nodes, dtype=np.int64)
        arrivals_of_values(tuple(graph), source, start, NO_GOAL, arrival, via)
        return arrival[g]

    b = min(max(int((t - graph.grid_start) // graph.step), 0), graph.cost.shape[0] - 1)
    slots = range(graph.indptr[u], graph.indptr[u + 1])
    actions = [arrive(graph.targets[s], t + graph.cost[b, s]) - t for s in slots]
    return arrive(u, t) - t, actions, arrive(u, t + plan.wait) - t


def goal_times_of(env: TopoNavEnv) -> GoalTimes:
    return GoalTimes(
        env.goal_times.planner,
        env.layout.mask,
        env.settings.wait_seconds,
        env.settings.time_budget,
        env.layout.cell_tables(env.clock),
    )


def test_goal_seconds_equal_one_search_per_action_on_a_world_with_doors():
    env = TopoNavEnv(CONFIG)
    clock = env.clock
    goal_times = goal_times_of(env)
    plan = goal_times.plan
    rng = np.random.default_rng(0)
    n_nodes = env.layout.n_nodes
    waited = 0
    for _ in range(3000):
        u, g = rng.integers(0, n_nodes, 2)
        t = rng.uniform(clock.start, clock.end)
        goal_times.observe(int(u), t, int(g), 0.0)
        node, slots, wait = searched_seconds(plan, u, t, g)
        if u == g:
            np.testing.assert_array_equal(goal_times.seconds.action[0], 0.0)
            continue
        assert goal_times.seconds.node[0] == pytest.approx(node, abs=TOLERANCE)
        row = goal_times.seconds.action[0]
        np.testing.assert_allclose(row[: len(slots)], slots, rtol=0, atol=TOLERANCE)
        assert np.all(np.isinf(row[len(slots) : -1]))
        assert row[-1] == pytest.approx(wait, abs=TOLERANCE)
        waited += bool(np.isfinite(node) and min(slots, default=np.inf) > node)
    assert waited > 100  # routes that wait at their start were among the cases


def test_a_profile_is_over_budget_once_its_pieces_exceed_the_budget():
    compiled = TopoNavEnv(CONFIG).goal_times.planner.compiled
    full = GoalProfile(*goal_profile(compiled, 2, 2**40))
    total = full.pieces.shape[0]
    assert not full.over_budget and total > 100
    for budget in (1, total - 1):  # the last round alone leaves more than total - 1
        profile = GoalProfile(*goal_profile(compiled, 2, budget))
        assert profile.over_budget
        assert profile.node_start.size == profile.pieces.size == profile.bucket.size == 0
    within = GoalProfile(*goal_profile(compiled, 2, 10 * total))
    for mine, theirs in zip(within, full, strict=True):
        np.testing.assert_array_equal(mine, theirs)


def test_goals_over_budget_observe_the_searches_exactly_and_the_profiles_to_tolerance(
    monkeypatch,
):
    env = TopoNavEnv(CONFIG)
    rng = np.random.default_rng(2)
    n_nodes = env.layout.n_nodes
    cases = [
        (int(u), int(g), rng.uniform(env.clock.start, env.clock.end), rng.uniform(0, 100))
        for u, g in rng.integers(0, n_nodes, (1500, 2))
    ]
    profiled = goal_times_of(env)
    from_profiles = []
    for u, g, t, stay in cases:
        profiled.observe(u, t, g, stay)
        from_profiles.append((profiled.buffer.copy(), profiled.seconds.action[0].copy()))
    monkeypatch.setattr(goal_times_module, "MAX_PROFILE_PIECES", 1)
    searched = goal_times_of(env)
    assert all(profile_of(env.goal_times.planner, g).over_budget for g in range(n_nodes))
    for (u, g, t, stay), (buffer, action) in zip(cases, from_profiles, strict=True):
        node_seconds = searched.observe(u, t, g, stay)
        node, slots, wait = searched_seconds(searched.plan, u, t, g)
        row = searched.seconds.action[0]
        if u == g:
            np.testing.assert_array_equal(row, 0.0)
        else:
            assert node_seconds == searched.seconds.node[0] == node
            np.testing.assert_array_equal(row[: len(slots)], slots)
            assert np.all(np.isinf(row[len(slots) : -1])) and row[-1] == wait
        np.testing.assert_allclose(row, action, rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(searched.buffer, buffer, rtol=0, atol=1e-6)


def test_a_pickled_goal_times_observes_as_the_original():
    import pickle

    env = TopoNavEnv(CONFIG)
    original = env.goal_times
    copy = pickle.loads(pickle.dumps(original))
    assert not np.shares_memory(copy.buffer, original.buffer)
    rng = np.random.default_rng(1)
    for _ in range(200):
        u, g = (int(x) for x in rng.integers(0, env.layout.n_nodes, 2))
        t, stay = rng.uniform(env.clock.start, env.clock.end), rng.uniform(0, 100)
        original.observe(u, t, g, stay)
        copy.observe(u, t, g, stay)
        np.testing.assert_array_equal(copy.buffer, original.buffer)
        for mine, theirs in zip(original.seconds, copy.seconds, strict=True):
            np.testing.assert_array_equal(mine, theirs)
        stay_slot = original.slices["stay"]
        np.testing.assert_array_equal(
            original.buffer[stay_slot], np.float32(stay / (stay + DELAY_HALF))
        )


def test_goal_profiles_equal_searches_at_clock_cells_and_bin_starts():
    """Episodes start on clock cells, some on a forecast bin's first second: the profile's
    pieces must answer there as the search (which picks the bin by flooring) does."""
    from chronoenv.envs.goal_times import profile_of

    env = TopoNavEnv(CONFIG)
    planner, clock = env.goal_times.planner, env.clock
    graph = planner.search_graph
    n_nodes = env.layout.n_nodes
    rng = np.random.default_rng(2)
    bin_starts = planner.tables.bin_starts
    cells = clock.times[rng.integers(0, clock.count, 150)]
    times = np.concatenate([cells, rng.choice(bin_starts, 150), [bin_starts[0] - 3600.0]])
    for t in times.tolist():
        g = int(rng.integers(0, n_nodes))
        node_start, pieces, _ = profile_of(planner, g)
        start, offset, cap = pieces.T
        arrival, via = np.empty(n_nodes), np.empty(n_nodes, dtype=np.int64)
        for source in range(n_nodes):
            arrivals_of_values(tuple(graph), source, t, NO_GOAL, arrival, via)
            pieces = slice(node_start[source], node_start[source + 1])
            k = np.searchsorted(start[pieces], t, side="right") - 1
            profiled = min(t + offset[pieces][k], cap[pieces][k])
            if np.isinf(arrival[g]):
                assert np.isinf(profiled)
            else:
                assert profiled == pytest.approx(arrival[g], abs=TOLERANCE)


@pytest.mark.parametrize("bins_per_bucket", [None, 1.0, 3.0, 1000.0])
def test_bucketed_arrivals_read_the_piece_a_search_over_all_pieces_finds(bins_per_bucket):
    """The bucket index only narrows the binary search: at random times (before, inside
    and after the grid), at piece starts and at bucket boundaries (and one ulp either side),
    every node's arrival is the one of its last piece starting at or before the time; for
    the index `bucket_grid` chooses (None) and coarser ones, as on large maps."""
    from chronoenv.envs.goal_times import (
        _bucket_index,
        bucket_edge,
        bucket_grid,
        bucketed_arrival,
        profile_of,
    )

    env = TopoNavEnv(CONFIG)
    planner = env.goal_times.planner
    graph = planner.search_graph
    n_bins, n_nodes = graph.cost.shape[0], env.layout.n_nodes
    width, n_buckets = bucket_grid(graph.step, n_bins, n_nodes)
    if bins_per_bucket is not None:
        width, n_buckets = graph.step * bins_per_bucket, int(np.ceil(n_bins / bins_per_bucket))
    edges = np.array([bucket_edge(graph.grid_start, width, j) for j in range(n_buckets + 1)])
    rng = np.random.default_rng(3)
    buckets = (graph.grid_start, width, 1.0 / width)
    span = (graph.grid_start - 3 * graph.step, edges[-1] + 3 * graph.step)
    for goal in rng.choice(env.layout.n_nodes, 3, replace=False).tolist():
        node_start, pieces, bucket = profile_of(planner, goal)
        if bins_per_bucket is not None:
            bucket = _bucket_index(node_start, pieces[:, 0], graph.grid_start, width, n_buckets)
        assert bucket.shape == (n_nodes, n_buckets + 3)
        start, offset, cap = pieces.T
        finite = start[np.isfinite(start)]
        near = np.concatenate([edges, rng.choice(finite, 300)])
        times = np.concatenate(
            [rng.uniform(*span, 300), near, np.nextafter(near, -np.inf), np.nextafter(near, np.inf)]
        )
        for u in range(env.layout.n_nodes):
            first, end = node_start[u], node_start[u + 1]
            piece = first + np.searchsorted(start[first:end], times, side="right") - 1
            expected = np.minimum(times + offset[piece], cap[piece])
            got = [bucketed_arrival(pieces, bucket[None], 0, u, buckets, t) for t in times.tolist()]
            np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("n_nodes", [1, 10, 200, 2000, 20_000, 600_000])
@pytest.mark.parametrize("n_bins", [1, 96, 672, 2689, 35_040])
def test_bucket_grids_cover_the_grid_in_a_bounded_index(n_nodes, n_bins):
    """A goal's index (n_nodes x (K + 3) entries) stays within MAX_BUCKET_ENTRIES (or one
    bucket a node), its K buckets of `width` cover the grid's bins, and a map small enough
    keeps BUCKETS_PER_BIN buckets a bin."""
    from chronoenv.envs.goal_times import BUCKETS_PER_BIN, MAX_BUCKET_ENTRIES, bucket_grid

    step = 900.0
    width, n_buckets = bucket_grid(step, n_bins, n_nodes)
    assert n_buckets >= 1
    assert n_nodes * (n_buckets + 3) <= max(MAX_BUCKET_ENTRIES, 4 * n_nodes)
    assert n_buckets * width >= n_bins * step
    if n_nodes * (BUCKETS_PER_BIN * n_bins + 3) <= MAX_BUCKET_ENTRIES:
        assert (width, n_buckets) == (step / BUCKETS_PER_BIN, BUCKETS_PER_BIN * n_bins)
    else:  # at least half as fine as the cap allows
        assert 2 * n_buckets >= min(BUCKETS_PER_BIN * n_bins, MAX_BUCKET_ENTRIES // n_nodes - 3)


def test_clock_cells_are_the_floor_divisions_of_act_clock_cell():
    """`clock_cell` skips the floor division where the plain quotient settles it: on
    random times, cell boundaries (and an ulp either side), and steps that are not
    whole seconds, it must be `min(int((t - origin) // step), last)` as `ActClock.cell`."""
    from planners.td_dijkstra import clock_cell

    rng = np.random.default_rng(4)
    origin, last = 1_705_276_800.0, 10_079
    for step in (60.0, 0.1, 7.3, 900.0):
        bounds = origin + step * rng.integers(-5, last + 5, 400)
        times = np.concatenate(
            [
                rng.uniform(origin - 10 * step, origin + (last + 10) * step, 400),
                bounds,
                np.nextafter(bounds, -np.inf),
                np.nextafter(bounds, np.inf),
            ]
        )
        for t in times.tolist():
            assert clock_cell(origin, step, last, t) == min(int((t - origin) // step), last)
