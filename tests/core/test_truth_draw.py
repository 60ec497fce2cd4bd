"""The truth draw (`World.traverse`) of a day of clock cells for every edge, asked as edges
(1, E) x times (C, 1), against the same queries one at a time and flat, and against a naive
per-query reading of the world's tables written here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtri
from test_world import TUESDAY, tiny_world

from chronoenv.core.processes import GridTable, lognormal_factor
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.synthetic import synthetic_world


def day_of_cells(world, first_cell: int, cells: int):
    clock = world.clock
    start = clock.index(world.split_time) + first_cell
    return np.arange(len(world.edges))[None, :], clock.times[start : start + cells, None]


def naive_gridded(world, e: int, t: float, uniforms: np.ndarray) -> tuple[bool, float]:
    """One query read off the tables by hand: the bin, the success draw, the log-normal
    duration, the timeout of a failure or a closed door."""
    traversal = world.traversal
    grid = traversal.success_probability.grid
    b = math.floor((t - grid.start) / grid.step)
    success = uniforms[0] < traversal.success_probability.values[e, b]
    sigma = traversal.duration_noise
    duration = traversal.mean_duration.values[e, b] * math.exp(
        sigma * float(ndtri(uniforms[1])) - 0.5 * sigma**2
    )
    door = world.doors.of_edge[e]
    clock = world.clock
    closed = (
        door >= 0 and not world.doors.table.values[door, math.floor((t - clock.start) / clock.step)]
    )
    if not success or closed:
        return False, traversal.failure_duration
    return True, duration


@pytest.fixture(scope="module")
def generated():
    return synthetic_world(seed=3, n_rooms=2, weeks=2, learn_weeks=1)


def test_a_day_of_cells_equals_a_naive_reading_of_the_tables_query_by_query(generated):
    edges, times = day_of_cells(generated, 400, 90)  # 06:40-08:10: doors open at 07:30
    success, duration = generated.traverse(edges, times, np.random.default_rng(5))
    uniforms = np.random.default_rng(5).random((edges.size * times.size, 2))
    naive = [
        naive_gridded(generated, e, t, u)
        for (t, e), u in zip(((t, e) for t in times[:, 0] for e in edges[0]), uniforms, strict=True)
    ]
    expected_success = np.array([s for s, _ in naive]).reshape(success.shape)
    np.testing.assert_array_equal(success, expected_success)
    np.testing.assert_allclose(duration, np.array([d for _, d in naive]).reshape(success.shape))
    door_edges = generated.doors.of_edge >= 0
    closed = ~generated.door_open(edges, times)
    assert closed[:, door_edges].any() and (~closed[:, door_edges]).any()
    assert not success[closed].any() and (duration[closed] == 60.0).all()


@pytest.mark.parametrize("world_of", ["generated", "recorded"])
def test_a_day_of_cells_equals_the_same_queries_flat_and_one_at_a_time(world_of, generated):
    world = generated if world_of == "generated" else tiny_world()
    edges, times = day_of_cells(world, 590, 40)  # recorded: around Tuesday 10:00's attempt
    day = world.traverse(edges, times, np.random.default_rng(9))
    flat_edges, flat_times = (a.reshape(-1) for a in np.broadcast_arrays(edges, times))
    flat = world.traverse(flat_edges, flat_times, np.random.default_rng(9))
    one_rng = np.random.default_rng(9)
    singles = [
        world.traverse(int(e), float(t), one_rng)
        for e, t in zip(flat_edges, flat_times, strict=True)
    ]
    for k in range(2):
        assert day[k].shape == times.shape[:1] + edges.shape[1:] and day[k].flags.c_contiguous
        assert day[k].flags.writeable and flat[k].flags.writeable
        np.testing.assert_array_equal(day[k].reshape(-1), flat[k])
        np.testing.assert_array_equal(flat[k], [single[k] for single in singles])
    np.testing.assert_array_equal(
        world.expected_traversal(edges, times)[1].reshape(-1),
        world.expected_traversal(flat_edges, flat_times)[1],
    )
    # The caller owns the answers: writing them changes no later answer.
    expected = world.expected_traversal(edges, times)
    kept = [a.copy() for a in expected]
    for answer in expected:
        answer[...] = -1
    for again, before in zip(world.expected_traversal(edges, times), kept, strict=True):
        np.testing.assert_array_equal(again, before)


def test_traverse_draws_two_uniforms_per_query_in_one_call(generated):
    edges, times = day_of_cells(generated, 0, 30)
    rng, same = np.random.default_rng(2), np.random.default_rng(2)
    generated.traverse(edges, times, rng)
    same.random((edges.size * times.size, 2))
    assert rng.random() == same.random()


def test_a_recorded_world_with_a_door_fails_through_it_in_the_attempts_own_time():
    world = tiny_world()
    clock = world.clock
    shut = np.ones(clock.count, dtype=bool)
    shut[clock.index(TUESDAY + 10 * 3600) :] = False
    world.doors = world.doors.with_door([0], shut)
    edges, times = day_of_cells(world, 590, 20)
    success, duration = world.traverse(edges, times, np.random.default_rng(1))
    open_world = tiny_world()
    free_success, free_duration = open_world.traverse(edges, times, np.random.default_rng(1))
    closed = times[:, 0] >= TUESDAY + 10 * 3600
    assert (
        not success[closed, 0].any()
        and success[~closed, 0].tolist() == free_success[~closed, 0].tolist()
    )
    np.testing.assert_array_equal(duration, free_duration)
    np.testing.assert_array_equal(success[:, 1:], free_success[:, 1:])


def test_grid_table_gather_of_a_run_of_bins_equals_fancy_indexing():
    grid = TimeGrid(0.0, 1.0, 50)
    table = GridTable(grid, np.random.default_rng(0).random((4, 50)))
    rows = np.array([[3, 0, 0, 2]])
    for bins in ([[7], [8], [9]], [[7], [9], [8]], [[49]], np.empty((0, 1), np.int64)):
        bins = np.asarray(bins, dtype=np.int64)
        np.testing.assert_array_equal(table.gather(rows, bins), table.values[rows, bins])


def test_lognormal_factor_in_place_is_bitwise_the_plain_formula():
    uniforms = np.random.default_rng(4).random((300, 2))[:, 1]
    for sigma in (0.0, 0.1, 0.35):
        plain = np.exp(sigma * ndtri(uniforms) - 0.5 * sigma**2)
        assert lognormal_factor(uniforms, sigma).tobytes() == plain.tobytes()
