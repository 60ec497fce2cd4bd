"""Info-terminal placement policies: slot means and roulette weights by hand, the oracle as an
upper bound of every policy on the truth."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from chronoenv.core.forecast import Forecast, build_forecast
from chronoenv.core.timegrid import TimeGrid
from chronoenv.data.synthetic import synthetic_world
from planners.oracle import truth_forecast
from planners.placement import (
    GreedyPlacement,
    RandomPlacement,
    RoulettePlacement,
    ShiftPlanner,
    binary_entropy,
    oracle_placement,
    presence_probability,
    slot_means,
    static_best_placement,
)
from predictors import Hist


def people_forecast(people, start=0.0, step=10.0) -> Forecast:
    people = np.asarray(people, dtype=np.float64)
    edges = np.ones((1, people.shape[1]))
    return Forecast(TimeGrid(start, step, people.shape[1]), edges, edges, people, "people")


@pytest.fixture(scope="module")
def world():
    return synthetic_world(seed=2, n_rooms=4, weeks=2, learn_weeks=1)


def test_slot_means_by_hand():
    forecast = people_forecast([[1.0, 2.0, 3.0], [4.0, 0.0, 0.0]])
    # window 0: the bin holding t; outside the grid: the first or last bin
    np.testing.assert_allclose(
        slot_means(forecast, 0, [0.0, 15.0, 29.9, -5.0, 99.0]), [1, 2, 3, 1, 3]
    )
    # [5, 20): 5 s of 1 and 10 s of 2
    assert slot_means(forecast, 0, 5.0, window=15.0) == pytest.approx(25 / 15)
    # [25, 45): 5 s of 3, then 15 s beyond the grid at the last bin's 3
    assert slot_means(forecast, 0, 25.0, window=20.0) == pytest.approx(3.0)
    # [-10, 10): 10 s before the grid at the first bin, then 10 s of bin 0
    assert slot_means(forecast, 1, -10.0, window=20.0) == pytest.approx(4.0)
    both = slot_means(forecast, np.array([0, 1])[:, None], np.array([[0.0, 10.0]]), window=10.0)
    np.testing.assert_allclose(both, [[1, 2], [4, 0]])
    with pytest.raises(ValueError, match="window"):
        slot_means(forecast, 0, 0.0, window=-1.0)
    with pytest.raises(ValueError, match="people"):
        slot_means(Forecast(forecast.grid, forecast.success, forecast.duration, None, "x"), 0, 0.0)


def test_presence_and_entropy_by_hand():
    np.testing.assert_allclose(presence_probability([0.0, np.log(2)]), [0.0, 0.5])
    np.testing.assert_allclose(presence_probability([0.3, 1.4], counts=False), [0.3, 1.0])
    np.testing.assert_allclose(binary_entropy([0.0, 0.5, 1.0, 0.25]), [0, 1, 0, 0.8112781244591328])


def test_greedy_takes_the_most_people_and_the_first_on_ties():
    forecast = people_forecast([[1.0, 5.0, 2.0], [3.0, 5.0, 0.0], [2.0, 1.0, 9.0]])
    np.testing.assert_array_equal(GreedyPlacement(forecast).choose([0.0, 10.0, 20.0]), [1, 0, 2])
    assert GreedyPlacement(forecast, candidates=[0, 1]).choose(20.0) == 0
    # over a 20 s slot from 0: node 1 averages 4, node 0 3, node 2 1.5
    assert GreedyPlacement(forecast, window=20.0).choose(0.0) == 1


def test_roulette_weights_by_hand_and_draw_frequencies():
    # presence probabilities 0, 0.5, 1 (counts=False): entropies 0, 1, 0
    forecast = people_forecast([[0.0], [0.5], [1.0]])
    roulette = RoulettePlacement(forecast, np.random.default_rng(0), counts=False)
    # r = 0.5: weights 0, 0.5 + 0.25, 0.5 -> 0, 0.6, 0.4
    np.testing.assert_allclose(roulette.weights(0.0)[:, 0], [0.0, 0.6, 0.4])
    draws = roulette.choose(np.zeros(20_000))
    frequencies = np.bincount(draws, minlength=3) / draws.size
    np.testing.assert_allclose(frequencies, [0.0, 0.6, 0.4], atol=0.015)
    exploit = RoulettePlacement(forecast, np.random.default_rng(0), exploration=0.0, counts=False)
    np.testing.assert_allclose(exploit.weights(0.0)[:, 0], [0.0, 1 / 3, 2 / 3])
    # Nobody anywhere and nothing uncertain: uniform.
    empty = RoulettePlacement(people_forecast([[0.0], [0.0]]), np.random.default_rng(0))
    np.testing.assert_allclose(empty.weights(0.0)[:, 0], [0.5, 0.5])
    # The same seed gives the same draws.
    again = RoulettePlacement(forecast, np.random.default_rng(0), counts=False)
    np.testing.assert_array_equal(again.choose(np.zeros(20_000)), draws)
    with pytest.raises(ValueError, match="exploration"):
        RoulettePlacement(forecast, np.random.default_rng(0), exploration=1.5)
    with pytest.raises(ValueError, match="rng"):
        RoulettePlacement(forecast, 0)


def test_random_placement_draws_only_candidates_uniformly():
    draws = RandomPlacement([2, 5, 7], np.random.default_rng(1)).choose(np.zeros(9000))
    assert set(np.unique(draws)) == {2, 5, 7}
    np.testing.assert_allclose(np.bincount(draws, minlength=8)[[2, 5, 7]] / 9000, 1 / 3, atol=0.02)
    assert isinstance(RandomPlacement([3], np.random.default_rng(1)).choose(5.0), int)


def test_static_best_is_the_node_with_the_highest_learn_mean(world):
    means = [world.people_samples(n)[1].mean() for n in range(len(world.nodes))]
    times = world.split_time + np.arange(0, 86400, 3600.0)
    np.testing.assert_array_equal(static_best_placement(world).choose(times), np.argmax(means))


def test_no_policy_meets_more_people_than_the_oracle(world):
    truth = truth_forecast(world)
    times = world.split_time + np.arange(0, 6 * 86400, 1800.0)
    window = 1800.0
    forecast = build_forecast(world, Hist(24), TimeGrid(world.split_time, 900.0, 7 * 96))
    rng = np.random.default_rng(0)
    policies = {
        "greedy": GreedyPlacement(forecast, window=window),
        "roulette": RoulettePlacement(forecast, rng, window=window),
        "random": RandomPlacement(np.arange(len(world.nodes)), rng),
        "static": static_best_placement(world),
    }
    best = slot_means(truth, oracle_placement(world, window=window).choose(times), times, window)
    # the oracle's choice is the best node in every slot
    every = slot_means(truth, np.arange(len(world.nodes))[:, None], times[None, :], window)
    np.testing.assert_allclose(best, every.max(axis=0))
    met = {}
    for name, policy in policies.items():
        met[name] = slot_means(truth, policy.choose(times), times, window)
        assert (met[name] <= best + 1e-12).all()
    # a forecast of the daily rhythm helps: greedy meets more people than a random terminal
    assert met["greedy"].sum() > met["random"].sum()


def shift_value(people, step, travel, slot, cost, start_node, shift_start, places) -> float:
    """A sequence's worth, integrating the people step function second by second (exact for
    the integer times used here): served person-seconds after arrival / slot - cost * travel.
    """
    people = np.asarray(people, dtype=float)
    total, at = 0.0, start_node
    for k, place in enumerate(places):
        if not np.isfinite(travel[at][place]):
            return -np.inf
        t0 = shift_start + k * slot
        seconds = np.arange(t0 + min(travel[at][place], slot), t0 + slot) + 0.5
        bins = np.clip((seconds // step).astype(int), 0, people.shape[1] - 1)
        total += people[place, bins].sum() / slot - cost * travel[at][place]
        at = place
    return total


def test_shift_planner_by_hand():
    # Node 1 has 3 people, node 0 one; going there takes half a 100 s slot.
    forecast = people_forecast([[1.0, 1.0], [3.0, 3.0]], step=100.0)
    travel = np.array([[0.0, 50.0], [50.0, 0.0]])
    plan = ShiftPlanner(forecast, travel, 100.0).plan(0, 0.0, 3)
    np.testing.assert_array_equal(plan, [1, 1, 1])  # worth 1.5 + 3 + 3 against 3 for staying
    # A travel cost of 0.1 per second (5 per trip: 1.5 - 5 + 3 + 3 < 3) makes it not worth it.
    np.testing.assert_array_equal(
        ShiftPlanner(forecast, travel, 100.0, 0.1).plan(0, 0.0, 3), [0, 0, 0]
    )
    with pytest.raises(ValueError, match="travel"):
        ShiftPlanner(forecast, np.zeros((3, 3)), 100.0)


@pytest.mark.parametrize("seed", range(5))
def test_shift_planner_equals_brute_force_over_every_sequence(seed):
    rng = np.random.default_rng(seed)
    n, n_slots, slot, step = 3, 4, 100.0, 50.0
    people = rng.integers(0, 5, (n, 10)).astype(float)
    travel = rng.integers(10, 150, (n, n)).astype(float)
    np.fill_diagonal(travel, 0.0)
    travel[0, 2] = np.inf  # no path from 0 to 2
    forecast = people_forecast(people, step=step)
    cost = 0.01
    plan = ShiftPlanner(forecast, travel, slot, cost).plan(1, 20.0, n_slots)
    values = [
        shift_value(people, step, travel, slot, cost, 1, 20.0, places)
        for places in itertools.product(range(n), repeat=n_slots)
    ]
    got = shift_value(people, step, travel, slot, cost, 1, 20.0, plan)
    assert got == pytest.approx(max(values))
    greedy = GreedyPlacement(forecast, window=slot).choose(20.0 + slot * np.arange(n_slots))
    assert got >= shift_value(people, step, travel, slot, cost, 1, 20.0, greedy) - 1e-12
